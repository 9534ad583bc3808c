"""Write the figures of a passed ``make image-test`` into docs/container.md (scripts/image_test.sh).

The block between the two markers of that file is replaced; the rest of it is left as it is.
Input comes from the environment: FIGURES (the JSON of tests/image/check_image.py), PASSED,
SKIPPED, DURATION, PHASES (``name=seconds`` words), BASE, BASE_HOW, ENGINE, STARTED_ENGINE, DOC
and LOAD (the 1-minute load average at the start and at the end).
"""

from __future__ import annotations

import json
import os
import platform
import re
import sys
from datetime import UTC, datetime
from pathlib import Path

BEGIN = "<!-- image-test result: begin (written by scripts/image_test.sh) -->"
END = "<!-- image-test result: end -->"
PHASE_NAMES = {
    "engine": "engine (install and start)",
    "base": "base bootstrap",
    "build": "image build",
    "install_wait": "waiting for make install",
    "checks": "checks",
    "stop": "stop and clean up",
}


def _seconds(value: float) -> str:
    return f"{value:.1f} s" if value < 100 else f"{value:.0f} s"


def _load(words: str) -> str:
    """``"start end"`` 1-minute load averages as text."""
    start, _, end = words.partition(" ")
    return f"{start} at the start, {end} at the end" if start and end else "unknown"


def _reference(figures: dict) -> str:
    """The start-up of `python -m smoothpath.service` from the checkout, same run, and the container's ratio to it."""
    reference = figures.get("reference_startup_to_ready_s")
    if not reference:
        return ""
    return (
        f"; `python -m smoothpath.service` from the checkout, in the same run: {_seconds(reference)}, "
        f"the container {figures['startup_to_ready_s'] / reference:.2f} times that"
    )


def block(env: dict[str, str]) -> str:
    figures = json.loads(env["FIGURES"])
    size = figures["image_size_bytes"]
    phases = dict(word.split("=", 1) for word in env.get("PHASES", "").split())
    phase_text = ", ".join(f"{PHASE_NAMES.get(name, name)} {float(value):.0f} s" for name, value in phases.items())
    passed, skipped = int(env["PASSED"]), int(env.get("SKIPPED") or 0)
    checks = f"{passed} checks passed" + (f", {skipped} skipped" if skipped else "")
    engine = f"Docker Engine {env['ENGINE']}" + (
        " (started by this run, stopped at its end)" if env.get("STARTED_ENGINE") == "yes" else " (already running)"
    )
    served = " + ".join(str(count) for count in figures["two_workers_served"])
    rows = [
        (
            "image",
            f"`{figures['image']}`: {size / 1e6:.0f} MB ({size / 2**20:.0f} MiB), {figures['image_layers']} layers",
        ),
        ("base image", f"`{env['BASE']}`, {env['BASE_HOW']}"),
        ("engine", engine),
        (
            "start-up to ready in the container",
            f"{_seconds(figures['startup_to_ready_s'])} (container start to the first 200 from /ready; "
            f"{figures['ready_polls_refused']} polls refused and {figures['ready_polls_503']} answered 503 before it)"
            + _reference(figures),
        ),
        (
            "Docker health check",
            f"healthy {_seconds(figures['healthy_after_s'])} after the start "
            f"(start period {figures['start_period_s']:g} s, interval {figures['health_interval_s']:g} s)",
        ),
        (
            "SIGTERM during a slow request",
            f"a {figures['slow_batch_items']:,}-item /plan/batch answered in full "
            f"{_seconds(figures['sigterm_request_in_flight_s'])} after the signal; exit 0 "
            f"{_seconds(figures['sigterm_to_exit_s'])} after it (grace period {figures['grace_period_s']} s)",
        ),
        ("two workers", f"/plan requests served per worker: {served}; /metrics gave the sum"),
        (
            "numpy, scipy in the image",
            f"{figures['image_numpy_scipy']['numpy']}, {figures['image_numpy_scipy']['scipy']} "
            "(the answers equal those of `python -m smoothpath.service` from the checkout)",
        ),
        (
            "duration of make image-test",
            f"{float(env['DURATION']):.0f} s; its steps (make install runs beside "
            f"the steps before the checks, the bootstrap beside the engine's "
            f"installation): {phase_text}",
        ),
        (
            "machine",
            f"{os.cpu_count()} cores, {platform.system()} {platform.release()}; load average "
            f"{_load(env.get('LOAD', ''))}",
        ),
    ]
    date = datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC")
    lines = [BEGIN, "", f"Last run: {date}, {checks}.", "", "| | |", "|---|---|"]
    lines += [f"| {name} | {value} |" for name, value in rows]
    lines += ["", END]
    return "\n".join(lines)


def main() -> int:
    env = dict(os.environ)
    doc = Path(env.get("DOC", "docs/container.md"))
    text = doc.read_text(encoding="utf-8")
    pattern = re.compile(re.escape(BEGIN) + r".*?" + re.escape(END), re.S)
    if not pattern.search(text):
        print(f"image_test_report: {doc} has no result block ({BEGIN} ... {END})", file=sys.stderr)
        return 1
    doc.write_text(pattern.sub(lambda _: block(env), text, count=1), encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
