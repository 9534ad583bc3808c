"""deploy/ (Kubernetes Deployment, Service, HorizontalPodAutoscaler) parses and agrees with the Dockerfile.

Same port, same probes (/health for liveness, /ready for readiness), the image's own entry
point, a non-root user with the Dockerfile's uid, and an autoscaler aimed at the Deployment.
"""

from __future__ import annotations

import json
import re
import shlex
from pathlib import Path

import pytest
import yaml

import smoothpath.service
from smoothpath.service.settings import Settings
from tests.service.test_packaging import dockerfile_instructions, final_stage, only

ROOT = Path(__file__).resolve().parents[2]
DEPLOY = ROOT / "deploy"


@pytest.fixture(scope="module")
def manifests() -> dict[str, dict]:
    docs: dict[str, dict] = {}
    for path in sorted(DEPLOY.glob("*.yaml")):
        for doc in yaml.safe_load_all(path.read_text(encoding="utf-8")):
            if doc is None:
                continue
            assert {"apiVersion", "kind"} <= set(doc), path
            if doc["kind"] == "Kustomization":
                continue
            assert doc["kind"] not in docs, f"two {doc['kind']}s"
            docs[doc["kind"]] = doc
    assert {"Deployment", "Service", "HorizontalPodAutoscaler"} <= set(docs)
    return docs


@pytest.fixture(scope="module")
def docker() -> dict:
    final = final_stage(dockerfile_instructions())
    env: dict[str, str] = {}
    for arguments in only(final, "ENV"):
        for token in shlex.split(arguments):
            key, _, value = token.partition("=")
            env[key] = value
    useradd = next(run for run in only(dockerfile_instructions(), "RUN") if "useradd" in run)
    return {
        "expose": [int(p) for p in only(final, "EXPOSE")],
        "cmd": json.loads(only(final, "CMD")[-1]),
        "env": env,
        "user": only(final, "USER")[-1],
        "uid": int(re.search(r"--uid\s+(\d+)", useradd).group(1)),  # type: ignore[union-attr]
        "healthcheck": only(final, "HEALTHCHECK")[0],
    }


def _container(deployment: dict) -> dict:
    (container,) = deployment["spec"]["template"]["spec"]["containers"]
    return container


def _port_number(container: dict, port) -> int:
    if isinstance(port, int):
        return port
    return next(p["containerPort"] for p in container["ports"] if p.get("name") == port)


def test_the_kustomization_lists_every_manifest() -> None:
    kustomization = yaml.safe_load((DEPLOY / "kustomization.yaml").read_text(encoding="utf-8"))
    listed = set(kustomization["resources"])
    assert listed == {p.name for p in DEPLOY.glob("*.yaml")} - {"kustomization.yaml"}


def test_the_container_port_is_the_dockerfiles_and_the_services(manifests, docker) -> None:
    container = _container(manifests["Deployment"])
    ports = {p["containerPort"] for p in container["ports"]}
    assert ports == set(docker["expose"]) == {int(docker["env"]["SMOOTHPATH_PORT"])} == {Settings().port}
    env = {e["name"]: e.get("value") for e in container.get("env", [])}
    assert env.get("SMOOTHPATH_PORT", docker["env"]["SMOOTHPATH_PORT"]) == docker["env"]["SMOOTHPATH_PORT"]
    assert env.get("SMOOTHPATH_HOST", docker["env"]["SMOOTHPATH_HOST"]) == "0.0.0.0"
    assert "SMOOTHPATH_WORKERS" in env and int(env["SMOOTHPATH_WORKERS"]) >= 1
    (svc_port,) = manifests["Service"]["spec"]["ports"]
    assert _port_number(container, svc_port["targetPort"]) in ports


def test_the_probes_are_health_and_ready_on_that_port(manifests, docker) -> None:
    container = _container(manifests["Deployment"])
    port = container["ports"][0]["containerPort"]
    live, ready = container["livenessProbe"]["httpGet"], container["readinessProbe"]["httpGet"]
    assert live["path"] == "/health" and _port_number(container, live["port"]) == port
    assert ready["path"] == "/ready" and _port_number(container, ready["port"]) == port
    if "startupProbe" in container:
        assert container["startupProbe"]["httpGet"]["path"] == "/ready"
    # the image's own health check asks the same liveness route on the same port
    assert "/health" in docker["healthcheck"] and "SMOOTHPATH_PORT" in docker["healthcheck"]


def test_the_container_runs_the_images_entry_point_as_its_non_root_user(manifests, docker) -> None:
    container = _container(manifests["Deployment"])
    assert docker["cmd"] == ["smoothpath", "serve"]
    assert container.get("command") in (None, docker["cmd"][:1], docker["cmd"])
    assert container.get("args") in (None, docker["cmd"][1:]) or container.get("command") == docker["cmd"]
    assert container["image"].split("/")[-1] == f"smoothpath:{smoothpath.service.__version__}"
    pod_security = manifests["Deployment"]["spec"]["template"]["spec"].get("securityContext", {})
    security = {**pod_security, **container.get("securityContext", {})}
    assert security["runAsNonRoot"] is True
    assert security["runAsUser"] == docker["uid"] == int(docker["user"].split(":")[0])
    assert security.get("allowPrivilegeEscalation") is False


def test_the_service_selects_the_deployments_pods(manifests) -> None:
    deployment, svc = manifests["Deployment"], manifests["Service"]
    labels = deployment["spec"]["template"]["metadata"]["labels"]
    assert deployment["spec"]["selector"]["matchLabels"].items() <= labels.items()
    assert svc["spec"]["selector"].items() <= labels.items()


def test_the_autoscaler_scales_the_deployment_on_cpu(manifests) -> None:
    hpa, deployment = manifests["HorizontalPodAutoscaler"], manifests["Deployment"]
    target = hpa["spec"]["scaleTargetRef"]
    assert (target["kind"], target["name"]) == ("Deployment", deployment["metadata"]["name"])
    assert 2 <= hpa["spec"]["minReplicas"] <= hpa["spec"]["maxReplicas"]
    (metric,) = hpa["spec"]["metrics"]
    assert metric["resource"]["name"] == "cpu"
    # utilisation is relative to the request: the container must request CPU
    assert _container(deployment)["resources"]["requests"]["cpu"]
    grace = deployment["spec"]["template"]["spec"]["terminationGracePeriodSeconds"]
    assert grace > 30  # longer than uvicorn's graceful shutdown (python -m smoothpath.service)
