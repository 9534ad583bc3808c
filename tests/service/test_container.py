"""The container build and its image test, checked without Docker (make image-test runs the image).

The Dockerfile takes its base as a build argument, hands the CA bundle to pip only as a BuildKit
secret, keeps the server command in its CMD alone; the image test's containers are run as
deploy/ runs the pod; its module is not part of make test; its report fills docs/container.md.
"""

from __future__ import annotations

import fnmatch
import importlib.util
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from tests.image.deploy_options import Deploy, _quantity
from tests.service.test_packaging import dockerfile_instructions, only, pip_install_of_project

ROOT = Path(__file__).resolve().parents[2]
DEPLOYMENT = ROOT / "deploy" / "deployment.yaml"


def _stages(instructions: list[tuple[str, str]]) -> tuple[list, list, list]:
    """The instructions before the first FROM, those of the build stage and those of the final one."""
    starts = [i for i, (name, _) in enumerate(instructions) if name == "FROM"]
    assert len(starts) == 2, starts
    return instructions[: starts[0]], instructions[starts[0] : starts[1]], instructions[starts[1] :]


def _seconds(duration: str) -> float:
    match = re.fullmatch(r"(\d+(?:\.\d+)?)(ms|s|m|h)", duration)
    assert match, duration
    return float(match.group(1)) * {"ms": 1e-3, "s": 1, "m": 60, "h": 3600}[match.group(2)]


def _make_recipe(target: str) -> str:
    text = (ROOT / "Makefile").read_text(encoding="utf-8")
    match = re.search(rf"^{re.escape(target)}:[^\n]*\n((?:\t[^\n]*\n)+)", text, re.M)
    assert match, f"no make {target}"
    return match.group(1).replace("\\\n", " ")


def test_the_base_is_a_build_argument_whose_default_is_the_published_image() -> None:
    before, build, final = _stages(dockerfile_instructions())
    assert before == [("ARG", "BASE=python:3.11-slim")]
    assert build[0] == ("FROM", "${BASE} AS build") and final[0] == ("FROM", "${BASE}")


def test_the_ca_bundle_reaches_pip_only_as_a_build_secret() -> None:
    instructions = dockerfile_instructions()
    (install,) = [run for run in only(instructions, "RUN") if pip_install_of_project(run) is not None]
    mount = re.match(r"--mount=type=secret,id=(\w+)\s", install)
    assert mount, "the project's pip install takes no secret"
    secret = mount.group(1)
    assert f"PIP_CERT=/run/secrets/{secret}" in install
    for name, arguments in instructions:
        if name in {"COPY", "ADD", "ARG", "ENV", "LABEL"}:
            assert not re.search(r"(?i)cert|\.pem|\.crt|bundle|secret", arguments), (name, arguments)
        elif name == "RUN" and arguments != install:
            assert "/run/secrets" not in arguments and "PIP_CERT" not in arguments, arguments
    recipe = _make_recipe("image")
    assert f"--secret id={secret},src=$(CA_BUNDLE)" in recipe
    assert "--build-arg" not in recipe.replace("--build-arg BASE=$(BASE)", "")


def test_the_build_runs_unchanged_on_a_debian_python() -> None:
    _, build, final = _stages(dockerfile_instructions())
    venv_on_path = next(
        i for i, (name, arguments) in enumerate(build) if name == "ENV" and "PATH=/opt/smoothpath/bin:" in arguments
    )
    # a Debian python has python3 only: `python` is the environment's, once it is on PATH
    for name, arguments in build[:venv_on_path]:
        if name == "RUN":
            assert re.search(r"\bpython3 -m venv /opt/smoothpath\b", arguments)
            assert not re.search(r"(?:^|[\s;&|])python(?:\s|$)", arguments), arguments
    # and its pip belongs to dpkg: apt removes it; a python.org build's goes with pip uninstall
    (removal,) = [arguments for name, arguments in final if name == "RUN" and "uninstall" in arguments]
    assert "dpkg-query" in removal and "apt-get purge" in removal and "python3-pip" in removal
    assert re.search(r"python3 -m pip uninstall --yes", removal)
    assert removal.rstrip().endswith("! python3 -m pip --version 2>/dev/null"), "the final stage must check pip is gone"


def test_the_server_command_is_in_one_place_the_cmd() -> None:
    instructions = dockerfile_instructions()
    naming = [
        (name, arguments)
        for name, arguments in instructions
        if re.search(r"smoothpath\W+serve\b|-m\W+smoothpath\.service\b", arguments)
    ]
    assert naming == [("CMD", '["smoothpath", "serve"]')]
    assert instructions[-1][0] == "CMD"


def test_the_health_check_can_pass_within_its_start_period() -> None:
    (healthcheck,) = only(dockerfile_instructions(), "HEALTHCHECK")
    options = dict(re.findall(r"--([\w-]+)=(\S+)", healthcheck.split("CMD", 1)[0]))
    interval, timeout, start = (_seconds(options[key]) for key in ("interval", "timeout", "start-period"))
    # Docker's first probe runs one interval after the start (no --start-interval in older engines)
    assert timeout < interval < start


def test_the_image_tests_containers_run_as_deploy_runs_the_pod() -> None:
    (deployment,) = [
        doc for doc in yaml.safe_load_all(DEPLOYMENT.read_text(encoding="utf-8")) if doc and doc["kind"] == "Deployment"
    ]
    pod = deployment["spec"]["template"]["spec"]
    (container,) = pod["containers"]
    options = Deploy.load().run_options(8123, {"SMOOTHPATH_WORKERS": "2"}, "smoothpath.image-test=x")
    pairs = {(options[i], options[i + 1]) for i in range(len(options) - 1)}
    assert ("--network", "host") in pairs and ("--label", "smoothpath.image-test=x") in pairs
    security = {**pod["securityContext"], **container["securityContext"]}
    assert ("--user", f"{security['runAsUser']}:{security['runAsGroup']}") in pairs
    assert security["readOnlyRootFilesystem"] is True and "--read-only" in options
    assert ("--cap-drop", "ALL") in pairs and ("--security-opt", "no-new-privileges") in pairs
    (volume,) = pod["volumes"]
    (mount,) = container["volumeMounts"]
    assert ("--tmpfs", f"{mount['mountPath']}:rw,size={_quantity(volume['emptyDir']['sizeLimit'])}") in pairs
    assert ("--stop-timeout", str(pod["terminationGracePeriodSeconds"])) in pairs
    assert ("--memory", str(_quantity(container["resources"]["limits"]["memory"]))) in pairs
    env = [options[i + 1] for i in range(len(options) - 1) if options[i] == "--env"]
    assert {
        "SMOOTHPATH_HOST=127.0.0.1",
        "SMOOTHPATH_PORT=8123",
        "SMOOTHPATH_WORKERS=2",
        "SMOOTHPATH_LOG_LEVEL=info",
    } <= set(env)
    assert "SMOOTHPATH_WORKERS=1" not in env and "SMOOTHPATH_HOST=0.0.0.0" not in env


def test_kubernetes_quantities_in_bytes() -> None:
    assert _quantity("64Mi") == 64 * 2**20 and _quantity("1Gi") == 2**30
    assert _quantity("512M") == 512 * 10**6 and _quantity("100k") == 100_000 and _quantity(4096) == 4096
    with pytest.raises(ValueError, match="unsupported quantity"):
        _quantity("1.5Gi")


def test_the_image_checks_are_not_collected_and_skip_without_an_image(pytestconfig, monkeypatch) -> None:
    # pytest collects a file under testpaths only when its name matches python_files
    patterns = pytestconfig.getini("python_files")
    modules = sorted((ROOT / "tests" / "image").glob("*.py"))
    assert modules and not [m.name for m in modules if any(fnmatch.fnmatch(m.name, p) for p in patterns)]
    # named on the command line without the script's environment, the whole module skips itself
    monkeypatch.delenv("SMOOTHPATH_IMAGE_TEST_IMAGE", raising=False)
    spec = importlib.util.spec_from_file_location(
        "check_image_without_docker", ROOT / "tests" / "image" / "check_image.py"
    )
    with pytest.raises(pytest.skip.Exception, match="run by make image-test"):
        spec.loader.exec_module(importlib.util.module_from_spec(spec))  # type: ignore[union-attr]


def test_make_image_test_runs_the_script() -> None:
    assert "scripts/image_test.sh" in _make_recipe("image-test")
    script = ROOT / "scripts" / "image_test.sh"
    assert os.access(script, os.X_OK)
    assert subprocess.run(["bash", "-n", str(script)], capture_output=True).returncode == 0
    text = script.read_text(encoding="utf-8")
    assert "set -euo pipefail" in text and re.search(r"^trap on_exit EXIT$", text, re.M)
    assert "--bridge=none" in text and "--iptables=false" in text


def _report_module():
    spec = importlib.util.spec_from_file_location("image_test_report", ROOT / "scripts" / "image_test_report.py")
    module = importlib.util.module_from_spec(spec)  # type: ignore[arg-type]
    spec.loader.exec_module(module)  # type: ignore[union-attr]
    return module


FIGURES = {
    "image": "smoothpath:0.1.0",
    "image_size_bytes": 447_399_171,
    "image_layers": 5,
    "startup_to_ready_s": 2.304,
    "reference_startup_to_ready_s": 1.28,
    "ready_polls_refused": 13,
    "ready_polls_503": 0,
    "healthy_after_s": 10.72,
    "start_period_s": 30.0,
    "health_interval_s": 10.0,
    "slow_batch_items": 10000,
    "sigterm_request_in_flight_s": 4.79,
    "sigterm_to_exit_s": 4.73,
    "grace_period_s": 45,
    "two_workers_served": [19, 21],
    "image_numpy_scipy": {"numpy": "2.4.6", "scipy": "1.17.1"},
}


def test_the_report_replaces_the_result_block_of_the_doc_only(tmp_path: Path) -> None:
    report = _report_module()
    doc = tmp_path / "container.md"
    doc.write_text(f"# Title\n\nBefore.\n\n{report.BEGIN}\nold figures\n{report.END}\n\nAfter.\n", encoding="utf-8")
    env = {
        "FIGURES": json.dumps(FIGURES),
        "PASSED": "9",
        "SKIPPED": "0",
        "DURATION": "183.4",
        "PHASES": "engine=15.2 base=61.0 build=52.3 checks=40.1",
        "BASE": "smoothpath-base:bookworm-python3",
        "BASE_HOW": "bootstrapped by this run with mmdebstrap",
        "ENGINE": "20.10.24",
        "STARTED_ENGINE": "yes",
        "LOAD": "3.5 4.25",
        "DOC": str(doc),
    }
    result = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "image_test_report.py")],
        env={**os.environ, **env},
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 0, result.stderr
    text = doc.read_text(encoding="utf-8")
    assert text.startswith("# Title\n\nBefore.\n\n" + report.BEGIN) and text.endswith(report.END + "\n\nAfter.\n")
    assert "old figures" not in text
    assert re.search(r"Last run: \d{4}-\d\d-\d\d \d\d:\d\d UTC, 9 checks passed\.", text)
    assert "447 MB (427 MiB), 5 layers" in text and "2.3 s" in text and "19 + 21" in text
    assert "in the same run: 1.3 s, the container 1.80 times that" in text
    assert (
        "183 s; its steps" in text
        and "engine (install and start) 15 s, base bootstrap 61 s, image build 52 s, checks 40 s" in text
    )
    assert "load average 3.5 at the start, 4.25 at the end" in text
    assert "(started by this run, stopped at its end)" in text


def test_the_doc_holds_the_last_runs_figures() -> None:
    report = _report_module()
    text = (ROOT / "docs" / "container.md").read_text(encoding="utf-8")
    block = text.split(report.BEGIN, 1)[1].split(report.END, 1)[0]
    assert re.search(r"Last run: \d{4}-\d\d-\d\d \d\d:\d\d UTC, \d+ checks passed", block)
    for row in ("| image | ", "| start-up to ready in the container | ", "| duration of make image-test | "):
        assert row in block
