"""The wheel as a user installs it: one top-level name, the console script, and a server that runs
outside the checkout.

The wheel is built (pip, with build isolation, as any installer builds it) from a copy of only
what the Dockerfile copies into its build stage: pyproject.toml, README.md and the package
folders.  It is installed into a fresh virtual environment without pip and without the project's
dependencies, which come from the test environment through a path file (the editable install of
the checkout is not on that path: a path file's own path files are not read), and the server is
started from a temporary directory, so nothing can be imported from the checkout.
"""

from __future__ import annotations

import json
import os
import shutil
import socket
import subprocess
import sys
import sysconfig
import time
import urllib.error
import urllib.request
import venv
import zipfile
from pathlib import Path

import pytest

import smoothpath

ROOT = Path(__file__).resolve().parent.parent
#: What the wheel is built from (the Dockerfile's build stage copies the same).
SOURCES = ("pyproject.toml", "README.md", "smoothpath", "core", "service", "client")
#: Seconds for the installed server to answer /health.
START_TIMEOUT_S = 60


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    src = tmp_path_factory.mktemp("src")
    for name in SOURCES:
        path = ROOT / name
        if path.is_dir():
            shutil.copytree(path, src / name, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
        else:
            shutil.copy2(path, src / name)
    out = tmp_path_factory.mktemp("dist")
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "--wheel-dir", str(out), str(src)],
        check=True,
        timeout=600,
    )
    (built,) = out.glob("smoothpath-*.whl")
    return built


def test_the_wheel_has_one_top_level_name_and_everything_it_serves(wheel):
    with zipfile.ZipFile(wheel) as archive:
        names = archive.namelist()
        top = {name.split("/")[0] for name in names}
        dist_info = f"smoothpath-{smoothpath.__version__}.dist-info"
        assert top == {"smoothpath", dist_info}, top
        if f"{dist_info}/top_level.txt" in names:
            assert archive.read(f"{dist_info}/top_level.txt").decode().split() == ["smoothpath"]
        entry_points = archive.read(f"{dist_info}/entry_points.txt").decode()
    assert "smoothpath = smoothpath.cli:main" in entry_points
    modules = {name for name in names if name.endswith(".py")}
    expected = {
        f"smoothpath/{folder_name}/{path.relative_to(ROOT / folder).as_posix()}"
        for folder_name, folder in (("core", "core"), ("service", "service"), ("client", "client"))
        for path in (ROOT / folder).rglob("*.py")
        if "__pycache__" not in path.parts
    }
    expected |= {f"smoothpath/{path.name}" for path in (ROOT / "smoothpath").glob("*.py")}
    assert expected <= modules, sorted(expected - modules)
    web = {f"smoothpath/service/web/{path.name}" for path in (ROOT / "service" / "web").iterdir() if path.is_file()}
    assert web and web <= set(names), sorted(web - set(names))


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _get(url: str, data: bytes | None = None) -> tuple[int, dict]:
    request = urllib.request.Request(url, data=data, headers={"Content-Type": "application/json"} if data else {})
    with urllib.request.urlopen(request, timeout=10) as response:
        return response.status, json.loads(response.read())


def test_the_installed_wheel_serves_from_outside_the_checkout(wheel, tmp_path):
    env_dir = tmp_path / "venv"
    venv.EnvBuilder(with_pip=False).create(env_dir)
    python = env_dir / "bin" / "python"
    subprocess.run(
        [sys.executable, "-m", "pip", "--python", str(python), "install", "--quiet", "--no-deps", str(wheel)],
        check=True,
        timeout=300,
    )
    site = Path(
        subprocess.check_output(
            [str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], text=True
        ).strip()
    )
    (site / "_smoothpath_test_deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    work = tmp_path / "elsewhere"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if not k.startswith(("SMOOTHPATH_", "PYTHON"))}
    where = subprocess.check_output(
        [
            str(python),
            "-c",
            "import smoothpath.core, smoothpath.service; "
            "print(smoothpath.core.__file__); print(smoothpath.service.__file__)",
        ],
        cwd=work,
        env=env,
        text=True,
    ).split()
    assert all(Path(p).is_relative_to(env_dir) for p in where), where
    for name in ("core", "service"):  # the repository's folder names are not import names
        found = subprocess.run([str(python), "-c", f"import {name}"], cwd=work, env=env, capture_output=True)
        assert found.returncode != 0, f"'import {name}' works in the installed environment"
    port = _free_port()
    env.update(SMOOTHPATH_HOST="127.0.0.1", SMOOTHPATH_PORT=str(port), SMOOTHPATH_LOG_LEVEL="warning")
    server = subprocess.Popen(
        [str(env_dir / "bin" / "smoothpath"), "serve"],
        cwd=work,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    try:
        deadline = time.monotonic() + START_TIMEOUT_S
        while True:
            try:
                status, body = _get(f"http://127.0.0.1:{port}/health")
                break
            except OSError:
                assert server.poll() is None, server.stderr.read().decode()
                assert time.monotonic() < deadline, "the installed server did not answer /health"
                time.sleep(0.2)
        assert (status, body) == (200, {"status": "ok"})
        while _get_status(f"http://127.0.0.1:{port}/ready") != 200:
            assert time.monotonic() < deadline, "the installed server did not become ready"
            time.sleep(0.2)
        plan = json.dumps(
            {
                "start": {"x": 0, "y": 0, "heading": 0},
                "goal": {"x": 10, "y": 5, "heading": 1},
                "limits": {"max_curvature": 1},
            }
        ).encode()
        status, answer = _get(f"http://127.0.0.1:{port}/plan", plan)
        assert status == 200 and answer["checks"]["end_position_error"] <= 1e-9
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=10) as page:
            assert page.status == 200 and b"smoothpath" in page.read()
    finally:
        server.terminate()
        server.wait(timeout=30)


def _get_status(url: str) -> int:
    try:
        with urllib.request.urlopen(url, timeout=10) as response:
            return response.status
    except urllib.error.HTTPError as exc:
        return exc.code
    except OSError:
        return 0


def test_the_console_script_and_python_m_agree(tmp_path):
    out = subprocess.run(
        [sys.executable, "-m", "smoothpath", "--version"], capture_output=True, text=True, cwd=tmp_path
    )
    assert out.returncode == 0 and out.stdout.strip() == f"smoothpath {smoothpath.__version__}"
    bad = subprocess.run(
        [sys.executable, "-m", "smoothpath", "serve", "--port", "not-a-port"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=60,
    )
    assert bad.returncode == 2, bad.stderr
    assert "SMOOTHPATH_PORT" in bad.stderr, bad.stderr
