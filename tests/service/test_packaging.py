"""Packaging checks that need no Docker engine: Dockerfile, Makefile, README, CI script agree."""

from __future__ import annotations

import json
import os
import re
import shlex
from pathlib import Path

import smoothpath
import smoothpath.service
from smoothpath.service.settings import Settings

ROOT = Path(__file__).resolve().parents[2]
NEUTRAL_PIP_OPTIONS = {"--no-cache-dir", "-q", "--quiet", "--no-input", "--disable-pip-version-check"}


def dockerfile_instructions() -> list[tuple[str, str]]:
    """(INSTRUCTION, arguments) pairs, with continuation lines joined and comments dropped."""
    instructions: list[tuple[str, str]] = []
    pending = ""
    for raw in (ROOT / "Dockerfile").read_text(encoding="utf-8").splitlines():
        line = raw.strip()
        if not pending and (not line or line.startswith("#")):
            continue
        if line.startswith("#"):
            continue
        if line.endswith("\\"):
            pending += line[:-1] + " "
            continue
        pending += line
        keyword, _, arguments = pending.strip().partition(" ")
        instructions.append((keyword.upper(), arguments.strip()))
        pending = ""
    assert not pending, "Dockerfile ends with a continuation line"
    return instructions


def only(instructions: list[tuple[str, str]], keyword: str) -> list[str]:
    return [arguments for name, arguments in instructions if name == keyword]


def pip_install_of_project(command: str) -> list[str] | None:
    """The arguments of the `pip install` in `command` that installs the project (`.`), extras and
    neutral options removed; None if `command` installs something else."""
    if not re.search(r"\bpip install\b", command):
        return None
    tokens = shlex.split(command)
    for index in range(len(tokens) - 1):
        if tokens[index] == "pip" and tokens[index + 1] == "install":
            arguments: list[str] = []
            for token in tokens[index + 2 :]:
                if token in {"&&", ";", "||", "|"}:
                    break
                if token in NEUTRAL_PIP_OPTIONS:
                    continue
                arguments.append(re.sub(r"^(\.)\[[^\]]*\]$", r"\1", token))
            return arguments if "." in arguments else None
    return None


def package_dirs() -> dict[str, str]:
    """pyproject's [tool.setuptools.package-dir]: import name -> folder of the repository."""
    pyproject = (ROOT / "pyproject.toml").read_text(encoding="utf-8")
    table = re.search(r"^\[tool\.setuptools\.package-dir\]\n(.*?)(?:^\[|\Z)", pyproject, re.M | re.S)
    assert table, "pyproject.toml has no [tool.setuptools.package-dir]"
    pairs = re.findall(r'^"?([\w.]+)"?\s*=\s*"([^"]+)"', table.group(1), re.M)
    return dict(pairs)


def makefile_recipe_lines() -> list[str]:
    return [
        line.strip().lstrip("@")
        for line in (ROOT / "Makefile").read_text(encoding="utf-8").splitlines()
        if line.startswith("\t")
    ]


def makefile_install_commands() -> list[str]:
    return [line for line in makefile_recipe_lines() if pip_install_of_project(line) is not None]


def test_makefile_and_dockerfile_install_the_project_the_same_way() -> None:
    make_commands = makefile_install_commands()
    assert len(make_commands) == 1, make_commands
    assert "-m pip install" in make_commands[0]
    assert re.search(r"\.\[[^\]]*\btest\b[^\]]*\]", make_commands[0]), "make must install the test extra"

    docker_commands = [run for run in only(dockerfile_instructions(), "RUN") if pip_install_of_project(run) is not None]
    assert len(docker_commands) == 1, docker_commands
    assert "python -m pip install" in docker_commands[0]
    # The same install, except that the image's is not editable (its final stage has no sources).
    docker_args = pip_install_of_project(docker_commands[0])
    assert "-e" not in docker_args and "--editable" not in docker_args
    make_args = [arg for arg in pip_install_of_project(make_commands[0]) or [] if arg not in ("-e", "--editable")]
    assert docker_args == make_args


def final_stage(instructions: list[tuple[str, str]]) -> list[tuple[str, str]]:
    last = max(i for i, (name, _) in enumerate(instructions) if name == "FROM")
    return instructions[last:]


def test_dockerfile_is_two_stages_and_the_final_one_has_no_sources_nor_installers() -> None:
    instructions = dockerfile_instructions()
    # both stages on the one base, a build argument (tests/service/test_container.py: its default)
    assert only(instructions, "FROM") == ["${BASE} AS build", "${BASE}"]
    final = final_stage(instructions)
    copies = only(final, "COPY")
    assert copies and all(arguments.startswith("--from=build ") for arguments in copies), copies
    assert not any(pip_install_of_project(run) for run in only(final, "RUN"))
    assert any("pip uninstall" in run and "pip" in run.split("uninstall", 1)[1] for run in only(final, "RUN"))
    build_runs = [run for name, run in instructions[: len(instructions) - len(final)] if name == "RUN"]
    assert any("pip uninstall" in run for run in build_runs), "the installers must leave the copied environment"


def test_dockerfile_runs_the_service_as_a_non_root_user() -> None:
    instructions = dockerfile_instructions()
    assert json.loads(only(instructions, "CMD")[-1]) == ["smoothpath", "serve"]
    users = only(instructions, "USER")
    assert users and users[-1].split(":")[0] not in {"root", "0"}
    names = [name for name, _ in instructions]
    assert names.index("USER") > max(
        i for i, (name, args) in enumerate(instructions) if name == "RUN" and "pip install" in args
    )
    assert names.index("USER") < names.index("CMD")


def test_dockerfile_listens_on_all_interfaces_on_the_default_port() -> None:
    instructions = dockerfile_instructions()
    env: dict[str, str] = {}
    for arguments in only(instructions, "ENV"):
        for token in shlex.split(arguments):
            key, _, value = token.partition("=")
            env[key] = value
    assert env.get("SMOOTHPATH_HOST") == "0.0.0.0"
    port = Settings().port
    assert env.get("SMOOTHPATH_PORT", str(port)) == str(port)
    assert only(instructions, "EXPOSE") == [str(port)]


def test_dockerfile_healthcheck_probes_health_without_curl() -> None:
    (healthcheck,) = only(dockerfile_instructions(), "HEALTHCHECK")
    assert "CMD" in healthcheck
    command = healthcheck.split("CMD", 1)[1].strip()
    exec_form = json.loads(command)
    assert exec_form[:2] == ["python", "-c"]
    assert "urllib.request" in exec_form[2] and "/health" in exec_form[2]
    assert "curl" not in healthcheck and "wget" not in healthcheck
    compile(exec_form[2], "<healthcheck>", "exec")


def test_dockerfile_copies_everything_the_install_needs() -> None:
    copied: set[str] = set()
    for arguments in only(dockerfile_instructions(), "COPY"):
        sources = [token for token in shlex.split(arguments) if not token.startswith("--")][:-1]
        copied.update(source.rstrip("/") for source in sources)
    pyproject = (ROOT / "pyproject.toml").read_text(encoding="utf-8")
    packages = json.loads(re.search(r"^packages\s*=\s*(\[.*?\])", pyproject, re.M | re.S).group(1))  # type: ignore[union-attr]
    readme = re.search(r'^readme\s*=\s*"([^"]+)"', pyproject, re.M).group(1)  # type: ignore[union-attr]
    needed = {
        "pyproject.toml",
        readme,
        *(package_dirs()[p.split(".")[0] if p.count(".") == 0 else ".".join(p.split(".")[:2])] for p in packages),
    }
    assert needed <= copied, f"not copied into the image: {needed - copied}"
    ignored = {line.strip().rstrip("/") for line in (ROOT / ".dockerignore").read_text(encoding="utf-8").splitlines()}
    assert not needed & ignored, f".dockerignore drops {needed & ignored}"
    assert {".venv", ".git"} <= ignored


def test_every_package_of_the_source_tree_is_installed() -> None:
    # a package missing from the list is missing from the wheel and the image (and only
    # fails there: the editable install of make test finds it in the source tree)
    pyproject = (ROOT / "pyproject.toml").read_text(encoding="utf-8")
    packages = set(json.loads(re.search(r"^packages\s*=\s*(\[.*?\])", pyproject, re.M | re.S).group(1)))  # type: ignore[union-attr]
    tree = {
        ".".join((name, *init.parent.relative_to(ROOT / folder).parts))
        for name, folder in package_dirs().items()
        for init in (ROOT / folder).rglob("__init__.py")
    }
    assert tree == packages, (
        f"in the source tree but not installed: {tree - packages}; listed but absent: {packages - tree}"
    )


def test_makefile_serves_and_tests_the_documented_way() -> None:
    text = (ROOT / "Makefile").read_text(encoding="utf-8")
    settings = Settings()
    assert re.search(rf"^HOST\s*\?=\s*{re.escape(settings.host)}\s*$", text, re.M)
    assert re.search(rf"^PORT\s*\?=\s*{settings.port}\s*$", text, re.M)
    recipes = makefile_recipe_lines()
    assert any(
        "smoothpath serve" in line and "SMOOTHPATH_HOST=$(HOST)" in line and "SMOOTHPATH_PORT=$(PORT)" in line
        for line in recipes
    )
    assert any("-m pytest" in line for line in recipes)
    assert any("scripts/export_openapi.py" in line for line in recipes)
    for target in ("run", "test", "openapi", "bench", "load"):
        assert re.search(rf"^{target}:", text, re.M), f"no make {target}"
    assert re.search(r"^\$\(STAMP\):\s*pyproject\.toml", text, re.M), "the install stamp must depend on pyproject.toml"


def test_readme_starts_with_make_run_and_make_test() -> None:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    assert text.startswith("# "), "README.md must start with a title"
    block = re.search(r"^```[^\n]*\n(.*?)^```", text, re.M | re.S)
    assert block, "README.md has no code block"
    lines = (line.split("#", 1)[0].strip() for line in block.group(1).splitlines())
    commands = [" ".join(line.split()) for line in lines if line]
    assert commands[:2] == ["make run", "make test"]
    assert "/profile" in text


def test_ci_script_runs_make_test() -> None:
    script = ROOT / ".ci" / "run"
    text = script.read_text(encoding="utf-8")
    assert text.startswith("#!/usr/bin/env bash") or text.startswith("#!/bin/bash")
    assert "set -euo pipefail" in text
    assert any(line.strip() == "make test" for line in text.splitlines())
    if os.name == "posix":
        assert os.access(script, os.X_OK), ".ci/run must be executable"


def test_package_version_matches_pyproject() -> None:
    pyproject = (ROOT / "pyproject.toml").read_text(encoding="utf-8")
    version = re.search(r'^version\s*=\s*"([^"]+)"', pyproject, re.M)
    assert version and smoothpath.__version__ == version.group(1)
    assert smoothpath.service.__version__ == version.group(1)


def test_the_distribution_is_marked_typed() -> None:
    # PEP 561: with py.typed in the wheel, a type checker reads the client's (and the core's)
    # annotations where the package is installed; without it, it treats the package as untyped
    import importlib.resources
    import tomllib

    assert importlib.resources.files("smoothpath").joinpath("py.typed").is_file()
    data = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["setuptools"]["package-data"]
    assert "py.typed" in data["smoothpath"]
