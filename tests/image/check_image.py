"""The image, built and run: the checks of ``make image-test`` (scripts/image_test.sh runs this module).

Every container runs as deploy/deployment.yaml runs the pod: its user and group, a read-only root
file system with deploy/'s emptyDir volumes as tmpfs mounts of the same size, all capabilities
dropped, no privilege escalation, deploy/'s memory limit and environment, and docker stop's timeout
set to deploy/'s grace period.  Everything talks over ``--network host`` on loopback: the server
binds 127.0.0.1 on a free port (SMOOTHPATH_HOST/SMOOTHPATH_PORT override deploy/'s values only).

The module is not collected by ``make test`` (its name is not ``test_*.py``) and skips itself when
it is run without the environment the script sets:

=================================  ================================================================
SMOOTHPATH_IMAGE_TEST_IMAGE        the image to check (required)
SMOOTHPATH_IMAGE_TEST_DOCKER       the docker client (default ``docker``)
SMOOTHPATH_IMAGE_TEST_LABEL        ``key=value`` label of every container started here (the script
                                   removes what carries it, also when a check fails)
SMOOTHPATH_IMAGE_TEST_CANARY       a line of the CA bundle handed to the build as a secret: it must
                                   be nowhere in the image (layers, configuration, history)
SMOOTHPATH_IMAGE_TEST_REPORT       JSON file for the figures (start-up, size, ...)
=================================  ================================================================
"""

from __future__ import annotations

import json
import math
import os
import random
import re
import socket
import subprocess
import tarfile
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path

import httpx
import pytest

from tests.image.deploy_options import Deploy
from tests.service.test_packaging import dockerfile_instructions, only

IMAGE = os.environ.get("SMOOTHPATH_IMAGE_TEST_IMAGE", "")
if not IMAGE:
    pytest.skip(
        "run by make image-test (scripts/image_test.sh): needs a Docker engine and a built image",
        allow_module_level=True,
    )
DOCKER = os.environ.get("SMOOTHPATH_IMAGE_TEST_DOCKER", "docker")
LABEL = os.environ.get("SMOOTHPATH_IMAGE_TEST_LABEL", "smoothpath.image-test=manual")
CANARY = os.environ.get("SMOOTHPATH_IMAGE_TEST_CANARY", "")
REPORT = os.environ.get("SMOOTHPATH_IMAGE_TEST_REPORT", "")

ROOT = Path(__file__).resolve().parents[2]
JSON = {"content-type": "application/json"}
#: Longest wait for a container's first /ready 200 (deploy/'s startup probe allows 2 s x 60).
READY_TIMEOUT_S = 120
#: How often /ready is asked while a container starts (s).
POLL_S = 0.02
#: Items of the slow request (a /plan/batch of this many takes seconds to solve and answer).
SLOW_BATCH_ITEMS = 5_000
SEED = 23

FIG13 = {
    "start": {"x": 10.0, "y": 0.0, "heading": math.radians(30)},
    "goal": {"x": 0.0, "y": 10.0, "heading": math.radians(60)},
    "limits": {"max_curvature": 1.0},
    "shape": {"c": 1.0},
    "sampling": {"count": 25},
}


# --------------------------------------------------------------------------------------------------
# docker and deploy/


def docker(*args: str, timeout: float = 120, check: bool = True, text: bool = True) -> subprocess.CompletedProcess:
    result = subprocess.run([DOCKER, *args], capture_output=True, text=text, timeout=timeout)
    if check and result.returncode != 0:
        raise AssertionError(f"docker {' '.join(args[:3])} ... exited {result.returncode}: {result.stderr!s:.2000}")
    return result


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def _timestamp(value: str) -> float:
    """Docker's RFC 3339 time (nanoseconds) as seconds since the epoch."""
    match = re.fullmatch(r"(\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d)(?:\.(\d+))?Z", value)
    assert match, value
    whole = datetime.strptime(match.group(1), "%Y-%m-%dT%H:%M:%S").replace(tzinfo=UTC).timestamp()
    return whole + float("0." + (match.group(2) or "0"))


@dataclass
class Readiness:
    """What /ready answered from the container's start to its first 200."""

    refused: int = 0
    not_ready: int = 0
    other: list[int] = field(default_factory=list)
    first_ready: dict | None = None
    ready_at: float = math.nan  # epoch seconds of the first 200


@dataclass
class Container:
    id: str
    port: int
    readiness: Readiness = field(default_factory=Readiness)

    @property
    def base(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def inspect(self) -> dict:
        return json.loads(docker("inspect", self.id).stdout)[0]

    def started_at(self) -> float:
        return _timestamp(self.inspect()["State"]["StartedAt"])

    def python(self, code: str) -> str:
        """Run ``python -c code`` inside the running container (its user, its environment)."""
        return docker("exec", self.id, "python", "-c", code).stdout

    def logs(self) -> str:
        result = docker("logs", "--tail", "40", self.id, check=False)
        return result.stdout + result.stderr

    def wait_ready(self) -> Readiness:
        record = self.readiness
        deadline = time.monotonic() + READY_TIMEOUT_S
        next_look = time.monotonic() + 1
        while time.monotonic() < deadline:
            try:
                response = httpx.get(f"{self.base}/ready", timeout=2)
            except httpx.TransportError:
                record.refused += 1
            else:
                if response.status_code == 200:
                    record.ready_at = time.time()
                    record.first_ready = response.json()
                    return record
                if response.status_code == 503:
                    assert response.json() == {"status": "not_ready"} and response.headers["retry-after"] == "1"
                    record.not_ready += 1
                else:
                    record.other.append(response.status_code)
            if time.monotonic() > next_look:  # docker inspect takes about 0.1 s: not at every poll
                if not self.inspect()["State"]["Running"]:
                    pytest.fail(f"the container exited before it was ready:\n{self.logs()}")
                next_look = time.monotonic() + 1
            time.sleep(POLL_S)
        pytest.fail(f"the container was not ready within {READY_TIMEOUT_S} s:\n{self.logs()}")

    def wait_exit(self, timeout: float) -> int:
        return int(docker("wait", self.id, timeout=timeout).stdout.strip())


@contextmanager
def started(deploy: Deploy, **env: str) -> Iterator[Container]:
    """The image in a container as deploy/ runs it, removed at the end."""
    port = _free_port()
    cid = docker("run", "--detach", *deploy.run_options(port, env, LABEL), IMAGE).stdout.strip()
    container = Container(cid, port)
    try:
        yield container
    finally:
        docker("rm", "--force", cid, check=False)


def metric(base: str, name: str, **labels: str) -> float:
    """Sum of the samples of ``name`` in GET /metrics whose labels include ``labels``."""
    text = httpx.get(f"{base}/metrics", timeout=10).text
    total = 0.0
    for line in text.splitlines():
        match = re.fullmatch(r"([a-zA-Z_:][\w:]*)(?:\{(.*)\})? (\S+)", line)
        if not match or match.group(1) != name:
            continue
        found = dict(re.findall(r'(\w+)="((?:[^"\\]|\\.)*)"', match.group(2) or ""))
        if labels.items() <= found.items():
            total += float(match.group(3))
    return total


# --------------------------------------------------------------------------------------------------
# fixtures


@pytest.fixture(scope="module")
def figures() -> Iterator[dict]:
    """Figures for the report; written to SMOOTHPATH_IMAGE_TEST_REPORT at the end of the module."""
    found: dict = {"image": IMAGE}
    yield found
    if REPORT:
        Path(REPORT).write_text(json.dumps(found, indent=2, sort_keys=True) + "\n", encoding="utf-8")


@pytest.fixture(scope="module")
def deploy() -> Deploy:
    return Deploy.load()


@pytest.fixture(scope="module")
def image_config() -> dict:
    return json.loads(docker("image", "inspect", IMAGE).stdout)[0]


@pytest.fixture(scope="module")
def main(deploy: Deploy, figures: dict) -> Iterator[Container]:
    """One container for the checks that do not stop it; its start-up is timed."""
    with started(deploy) as container:
        readiness = container.wait_ready()
        figures["startup_to_ready_s"] = round(readiness.ready_at - container.started_at(), 3)
        yield container


@pytest.fixture(scope="module")
def reference(running_service, figures: dict) -> Iterator[str]:
    """`python -m smoothpath.service` from the checkout (tests/conftest.py), for the same requests; its start-up
    to ready (polled every 0.1 s) is the reference for the container's."""
    started_at = time.time()
    with running_service() as service:
        figures["reference_startup_to_ready_s"] = round(time.time() - started_at, 3)
        yield service.base


# --------------------------------------------------------------------------------------------------
# checks


def test_the_image_runs_its_command_as_a_non_root_user_with_a_health_check(
    image_config: dict, deploy: Deploy, figures: dict
) -> None:
    config = image_config["Config"]
    user, _, group = config["User"].partition(":")
    assert user.isdigit() and int(user) != 0, f"USER {config['User']!r}: Kubernetes' runAsNonRoot needs a numeric uid"
    assert (int(user), int(group or user)) == (deploy.user, deploy.group)
    assert config["Cmd"] == json.loads(only(dockerfile_instructions(), "CMD")[-1]) and not config.get("Entrypoint")
    assert config["Healthcheck"]["Test"][:2] == ["CMD", "python"]
    env = dict(item.split("=", 1) for item in config["Env"])
    assert env["SMOOTHPATH_PORT"] == deploy.env.get("SMOOTHPATH_PORT", "8000")
    figures["image_size_bytes"] = int(image_config["Size"])
    figures["image_layers"] = len(image_config["RootFS"]["Layers"])


def test_ready_answers_200_only_once_the_cache_is_warm(main: Container, figures: dict) -> None:
    readiness = main.readiness
    # before its first 200 the server either did not answer yet (uvicorn listens once start-up has
    # warmed the cache) or answered 503 not_ready (checked as it came): nothing else
    assert readiness.other == []
    assert readiness.refused + readiness.not_ready > 0, "the first /ready was already 200: start-up was not seen"
    first = readiness.first_ready
    assert first is not None and first["status"] == "ready"
    assert first["misses"] >= 1 and first["size"] >= 1, f"ready before the warm-up built a pose table: {first}"
    assert httpx.get(f"{main.base}/ready", timeout=5).status_code == 200
    health = httpx.get(f"{main.base}/health", timeout=5)
    assert (health.status_code, health.json()) == (200, {"status": "ok"})
    figures["ready_polls_refused"] = readiness.refused
    figures["ready_polls_503"] = readiness.not_ready


def _without_timings(value):
    if isinstance(value, dict):
        return {key: _without_timings(item) for key, item in value.items() if key != "solve_time_ms"}
    if isinstance(value, list):
        return [_without_timings(item) for item in value]
    return value


def _answer(base: str, path: str, body: dict) -> tuple[int, str, object]:
    response = httpx.post(f"{base}{path}", json=body, timeout=60)
    return response.status_code, response.headers["content-type"], _without_timings(response.json())


def _plans() -> list[dict]:
    rng = random.Random(SEED)
    return [
        FIG13,
        {**FIG13, "limits": {"max_curvature": 0.5, "max_curvature_rate": 0.4}, "shape": {"c": "auto"}},
        {**FIG13, "limits": {"max_curvature": 1.0, "max_curvature_rate": 1.0, "max_curvature_accel": 2.0}},
        {**FIG13, "waypoints": [{"x": 5.0, "y": 8.0}, {"x": -3.0, "y": 4.0}], "sampling": {"count": 40}},
        {
            "start": {"x": rng.uniform(-20, 20), "y": rng.uniform(-20, 20), "heading": rng.uniform(-3, 3)},
            "goal": {"x": rng.uniform(-20, 20), "y": rng.uniform(-20, 20), "heading": rng.uniform(-3, 3)},
            "limits": {"max_curvature": 0.8, "max_curvature_rate": 0.5},
            "speed": 2.0,
        },
        {**FIG13, "limits": {"max_curvature": -1.0}},  # a 4xx naming the field: the same error answer
    ]


def _batch(n: int, seed: int = SEED) -> dict:
    rng = random.Random(seed)
    items = [
        {
            "start": {"x": rng.uniform(-20, 20), "y": rng.uniform(-20, 20), "heading": rng.uniform(-math.pi, math.pi)},
            "goal": {"x": rng.uniform(-20, 20), "y": rng.uniform(-20, 20), "heading": rng.uniform(-math.pi, math.pi)},
            "limits": {"max_curvature": 1.0, "max_curvature_rate": 1.0},
        }
        for _ in range(n)
    ]
    return {"items": items}


def test_plan_and_batch_answers_equal_those_of_python_m_service(main: Container, reference: str, figures: dict) -> None:
    requests = [("/plan", body) for body in _plans()]
    batch = _batch(40)
    batch["items"].append({**FIG13, "goal": {"x": 0.0, "y": 10.0}})  # one item at fault: its error in place
    requests.append(("/plan/batch", batch))
    requests.append(("/plan/batch", {**_batch(25, seed=SEED + 1), "samples": False}))
    statuses = []
    for path, body in requests:
        ours, theirs = _answer(main.base, path, body), _answer(reference, path, body)
        assert ours == theirs, f"{path}: the image's answer differs from python -m smoothpath.service's"
        statuses.append(ours[0])
    assert statuses.count(200) == len(requests) - 1 and 400 <= statuses[len(_plans()) - 1] < 500
    versions = "import json, numpy, scipy; print(json.dumps({'numpy': numpy.__version__, 'scipy': scipy.__version__}))"
    figures["image_numpy_scipy"] = json.loads(main.python(versions))


def test_it_runs_as_deploys_user_and_writes_nothing_outside_its_tmpfs(main: Container, deploy: Deploy) -> None:
    probe = r"""
import errno, json, os
status = dict(line.split(':', 1) for line in open('/proc/1/status').read().splitlines())
mounts = {line.split()[1]: line.split() for line in open('/proc/1/mounts')}
writes = {}
for directory in ('/', '/home/smoothpath', '/opt/smoothpath', '/tmp'):
    path = os.path.join(directory, '.image-test-probe')
    try:
        with open(path, 'w') as out:
            out.write('x')
        os.remove(path)
        writes[directory] = 'ok'
    except OSError as exc:
        writes[directory] = errno.errorcode[exc.errno]
maps = open('/proc/1/maps').read()
print(json.dumps({'uid': status['Uid'].split(), 'gid': status['Gid'].split(), 'cap_eff': status['CapEff'].strip(),
                  'no_new_privs': status['NoNewPrivs'].strip(), 'root': mounts['/'][3].split(','),
                  'tmpfs': {p: (m[2], m[3].split(',')) for p, m in mounts.items() if m[2] == 'tmpfs'},
                  'writes': writes, 'fast_server': ['httptools' in maps, 'uvloop' in maps]}))
"""
    seen = json.loads(main.python(probe))
    assert seen["uid"] == [str(deploy.user)] * 4 and seen["gid"] == [str(deploy.group)] * 4
    assert int(seen["cap_eff"], 16) == 0 and seen["no_new_privs"] == "1"
    assert "ro" in seen["root"] and deploy.read_only
    for path, size in deploy.tmpfs:
        kind, options = seen["tmpfs"][path]
        assert kind == "tmpfs" and "rw" in options and f"size={size // 1024}k" in options
    assert seen["writes"] == {"/": "EROFS", "/home/smoothpath": "EROFS", "/opt/smoothpath": "EROFS", "/tmp": "ok"}
    assert seen["fast_server"] == [True, True], "the image serves without httptools/uvloop"
    # the container's own layer is unchanged after it has served every request above
    assert docker("diff", main.id).stdout.strip() == ""


_COMPILER = re.compile(r"(?:^|/)(?:s?bin)/(?:[\w.-]*-)?(?:gcc|g\+\+|c\+\+|cc|clang|clang\+\+|tcc|ld|as)(?:-[\d.]+)?$")
_PIP = re.compile(r"(?:^|/)(?:s?bin/pip[\d.]*|(?:site|dist)-packages/pip(?:/.*)?)$")


def test_the_final_image_has_no_compiler_no_pip_and_no_source_tree(figures: dict) -> None:
    cid = docker("create", "--label", LABEL, IMAGE, "true").stdout.strip()  # never started
    try:
        export = subprocess.Popen([DOCKER, "export", cid], stdout=subprocess.PIPE)
        assert export.stdout is not None
        names: list[str] = []
        with tarfile.open(fileobj=export.stdout, mode="r|") as tar:
            names = [member.name.lstrip("./") for member in tar]
        assert export.wait(timeout=60) == 0
    finally:
        docker("rm", "--force", cid, check=False)
    assert names, "docker export gave an empty file system"
    assert [n for n in names if _COMPILER.search(n)] == []
    assert [n for n in names if _PIP.search(n)] == []
    assert [n for n in names if n == "src" or n.startswith("src/")] == []
    assert [n for n in names if n.endswith("pyproject.toml") or "__editable__" in n or n.endswith(".egg-link")] == []
    # every module of the checkout's packages is in the image once: the installed copy in the environment
    pyproject = (ROOT / "pyproject.toml").read_text(encoding="utf-8")
    packages = json.loads(re.search(r"^packages\s*=\s*(\[.*?\])", pyproject, re.M | re.S).group(1))  # type: ignore[union-attr]
    sources = sorted(
        {source for top in {name.split(".")[0] for name in packages} for source in (ROOT / top).rglob("*.py")}
    )
    assert sources
    for source in sources:
        relative = source.relative_to(ROOT).as_posix()
        installed = [n for n in names if n.endswith("/site-packages/" + relative)]
        elsewhere = [
            n
            for n in names
            if (n == relative or n.endswith("/" + relative))
            and "/site-packages/" not in n
            and "/dist-packages/" not in n
        ]
        assert len(installed) == 1 and installed[0].startswith("opt/smoothpath/") and not elsewhere, (
            f"{relative}: {installed + elsewhere}"
        )
    figures["image_files"] = len(names)


def test_the_ca_bundle_of_the_build_is_nowhere_in_the_image() -> None:
    if not CANARY:
        pytest.skip("the build had no CA bundle secret")
    needle = CANARY.encode()
    history = docker("history", "--no-trunc", "--format", "{{.CreatedBy}}", IMAGE).stdout
    assert CANARY not in history and CANARY not in docker("image", "inspect", IMAGE).stdout
    save = subprocess.Popen([DOCKER, "save", IMAGE], stdout=subprocess.PIPE)
    assert save.stdout is not None
    found, tail, total = False, b"", 0
    while chunk := save.stdout.read(1 << 20):
        total += len(chunk)
        if needle in tail + chunk:
            found = True
        tail = chunk[-len(needle) :]
    assert save.wait(timeout=120) == 0 and total > 0
    assert not found, "a layer of the image holds the CA bundle of the build"


def test_docker_reports_healthy_within_the_start_period(main: Container, image_config: dict, figures: dict) -> None:
    check = image_config["Config"]["Healthcheck"]
    start_period_s = check["StartPeriod"] / 1e9
    deadline = main.started_at() + start_period_s + check["Interval"] / 1e9 + 5
    while time.time() < deadline:
        health = main.inspect()["State"]["Health"]
        if health["Status"] == "healthy":
            break
        assert health["Status"] == "starting", health
        time.sleep(0.25)
    else:
        pytest.fail(f"not healthy {start_period_s:g} s after the start: {main.inspect()['State']['Health']}")
    first_pass = min(_timestamp(entry["End"]) for entry in health["Log"] if entry["ExitCode"] == 0)
    healthy_after = first_pass - main.started_at()
    assert healthy_after <= start_period_s, f"healthy {healthy_after:.1f} s after the start"
    figures["healthy_after_s"] = round(healthy_after, 2)
    figures["start_period_s"] = start_period_s
    figures["health_interval_s"] = check["Interval"] / 1e9


def test_sigterm_during_a_slow_request_lets_it_finish_and_exits_0_within_the_grace_period(
    deploy: Deploy, figures: dict
) -> None:
    body = json.dumps(_batch(SLOW_BATCH_ITEMS, seed=SEED + 2)).encode()
    with started(deploy) as container:
        container.wait_ready()
        answer: dict = {}

        def send() -> None:
            try:
                response = httpx.post(f"{container.base}/plan/batch", content=body, headers=JSON, timeout=300)
                answer["status"] = response.status_code
                answer["results"] = (
                    len(response.json().get("results", [])) if response.status_code == 200 else response.text[:500]
                )
            except Exception as exc:  # noqa: BLE001 - reported by the assertions below
                answer["error"] = repr(exc)
            answer["done"] = time.monotonic()

        sender = threading.Thread(target=send, daemon=True)
        sent = time.monotonic()
        sender.start()
        while metric(container.base, "smoothpath_solver_requests_in_flight") < 1:
            assert sender.is_alive(), f"the slow request ended before SIGTERM: {answer}"
            assert time.monotonic() - sent < 60, "the slow request never got in flight"
            time.sleep(0.02)
        signalled = time.monotonic()
        docker("kill", "--signal", "TERM", container.id)
        code = container.wait_exit(timeout=deploy.grace_s + 10)
        exited = time.monotonic()
        sender.join(timeout=60)
        assert answer.get("status") == 200 and answer.get("results") == SLOW_BATCH_ITEMS, answer
        assert answer["done"] > signalled, "the request had finished before the signal"
        assert code == 0, f"exit code {code}:\n{container.logs()}"
        assert exited - signalled < deploy.grace_s
    figures["sigterm_request_in_flight_s"] = round(answer["done"] - signalled, 2)
    figures["sigterm_to_exit_s"] = round(exited - signalled, 2)
    figures["grace_period_s"] = deploy.grace_s
    figures["slow_batch_items"] = SLOW_BATCH_ITEMS


_PER_WORKER = r"""
import json, os, shutil, tempfile
from prometheus_client import CollectorRegistry
from prometheus_client.multiprocess import MultiProcessCollector
workers = {}
for pid in filter(str.isdigit, os.listdir('/proc')):
    try:
        ppid = open(f'/proc/{pid}/stat').read().rsplit(')', 1)[1].split()[1]
        environ = dict(e.split('=', 1) for e in open(f'/proc/{pid}/environ').read().split('\0') if '=' in e)
    except OSError:
        continue
    directory = environ.get('PROMETHEUS_MULTIPROC_DIR')
    if ppid == '1' and directory and os.path.exists(os.path.join(directory, f'counter_{pid}.db')):
        workers[pid] = directory  # a worker: it has counted (its warm-up's cache miss at least)
served = {}
for pid, directory in workers.items():
    with tempfile.TemporaryDirectory() as alone:  # this worker's counters only
        shutil.copy(os.path.join(directory, f'counter_{pid}.db'), alone)
        registry = CollectorRegistry()
        MultiProcessCollector(registry, path=alone)
        served[pid] = sum(sample.value for family in registry.collect() for sample in family.samples
                          if sample.name == 'smoothpath_requests_total' and sample.labels.get('route') == '/plan')
print(json.dumps({'dirs': sorted(set(workers.values()), key=str), 'served': served}))
"""


def test_two_workers_serve_and_metrics_sums_both(deploy: Deploy, figures: dict) -> None:
    requests = 40
    with started(deploy, SMOOTHPATH_WORKERS="2") as container:
        container.wait_ready()
        # each worker warms its own cache at start-up: one miss each, two in the sum of both
        deadline = time.monotonic() + READY_TIMEOUT_S
        while (misses := metric(container.base, "smoothpath_pose_table_cache_misses_total")) < 2:
            assert time.monotonic() < deadline, f"one worker only warmed its cache ({misses:g} misses)"
            time.sleep(0.1)
        assert misses == 2
        for _ in range(requests):  # a new connection each: the workers take them in turn
            response = httpx.post(f"{container.base}/plan", json={**FIG13, "sampling": {"count": 3}}, timeout=30)
            assert response.status_code == 200, response.text
        assert metric(container.base, "smoothpath_requests_total", route="/plan", status="200") == requests
        seen = json.loads(container.python(_PER_WORKER))
        assert len(seen["served"]) == 2, seen
        assert all(count > 0 for count in seen["served"].values()), f"one worker served nothing: {seen}"
        assert sum(seen["served"].values()) == requests
        (directory,) = seen["dirs"]
        assert any(directory.startswith(path.rstrip("/") + "/") for path, _ in deploy.tmpfs), directory
        docker("kill", "--signal", "TERM", container.id)
        assert container.wait_exit(timeout=deploy.grace_s + 10) == 0, container.logs()
    figures["two_workers_served"] = sorted(int(count) for count in seen["served"].values())
