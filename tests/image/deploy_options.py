"""deploy/deployment.yaml's pod, as ``docker run`` options (tests/image/check_image.py runs the image so).

Importable without Docker: make test checks the options (tests/service/test_container.py).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[2]
DEPLOYMENT = ROOT / "deploy" / "deployment.yaml"


def _quantity(value: str | int) -> int:
    """A Kubernetes quantity (``64Mi``, ``1Gi``, ``512M``, ``1000``) in bytes."""
    units = {"Ki": 2**10, "Mi": 2**20, "Gi": 2**30, "Ti": 2**40, "k": 10**3, "M": 10**6, "G": 10**9, "T": 10**12}
    match = re.fullmatch(r"(\d+)([KMGT]i?|k)?", str(value))
    if not match:
        raise ValueError(f"unsupported quantity {value!r} in {DEPLOYMENT.name}")
    return int(match.group(1)) * units.get(match.group(2) or "", 1)


@dataclass(frozen=True)
class Deploy:
    """What deploy/deployment.yaml sets for the pod's one container, as docker run options."""

    user: int
    group: int
    read_only: bool
    drop: tuple[str, ...]
    no_new_privileges: bool
    tmpfs: tuple[tuple[str, int], ...]
    memory: int | None
    grace_s: int
    env: dict[str, str] = field(default_factory=dict)

    @classmethod
    def load(cls) -> Deploy:
        docs = [doc for doc in yaml.safe_load_all(DEPLOYMENT.read_text(encoding="utf-8")) if doc]
        (deployment,) = [doc for doc in docs if doc["kind"] == "Deployment"]
        pod = deployment["spec"]["template"]["spec"]
        (container,) = pod["containers"]
        security = {**pod.get("securityContext", {}), **container.get("securityContext", {})}
        volumes = {volume["name"]: volume for volume in pod.get("volumes", [])}
        tmpfs = []
        for mount in container.get("volumeMounts", []):
            volume = volumes[mount["name"]]
            if "emptyDir" not in volume:
                raise ValueError(f"volume {mount['name']}: only emptyDir volumes are run (as tmpfs) here")
            tmpfs.append((mount["mountPath"], _quantity(volume["emptyDir"].get("sizeLimit", "64Mi"))))
        limits = container.get("resources", {}).get("limits", {})
        return cls(
            user=int(security["runAsUser"]),
            group=int(security.get("runAsGroup", security["runAsUser"])),
            read_only=bool(security.get("readOnlyRootFilesystem")),
            drop=tuple(security.get("capabilities", {}).get("drop", ())),
            no_new_privileges=security.get("allowPrivilegeEscalation") is False,
            tmpfs=tuple(tmpfs),
            memory=_quantity(limits["memory"]) if "memory" in limits else None,
            grace_s=int(pod.get("terminationGracePeriodSeconds", 30)),
            env={item["name"]: str(item["value"]) for item in container.get("env", []) if "value" in item},
        )

    def run_options(self, port: int, env: dict[str, str], label: str) -> list[str]:
        """Host network, the server on 127.0.0.1:``port`` (deploy/'s environment, then ``env``)."""
        options = [
            "--network",
            "host",
            "--label",
            label,
            "--user",
            f"{self.user}:{self.group}",
            "--stop-timeout",
            str(self.grace_s),
        ]
        if self.read_only:
            options.append("--read-only")
        for capability in self.drop:
            options += ["--cap-drop", capability]
        if self.no_new_privileges:
            options += ["--security-opt", "no-new-privileges"]
        for path, size in self.tmpfs:
            options += ["--tmpfs", f"{path}:rw,size={size}"]
        if self.memory:
            options += ["--memory", str(self.memory)]
        for key, value in {**self.env, "SMOOTHPATH_HOST": "127.0.0.1", "SMOOTHPATH_PORT": str(port), **env}.items():
            options += ["--env", f"{key}={value}"]
        return options
