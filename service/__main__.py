"""``python -m service``: serve the app with uvicorn, host/port/workers from SMOOTHPATH_* settings."""

from __future__ import annotations

import copy
import sys
from typing import Any

import uvicorn
from uvicorn.config import LOGGING_CONFIG

from .settings import Settings, SettingsError


def log_config(level: str) -> dict[str, Any]:
    """uvicorn's logging set-up, plus the service's own ``smoothpath`` loggers on the same handler."""
    config = copy.deepcopy(LOGGING_CONFIG)
    config["loggers"]["smoothpath"] = {"handlers": ["default"], "level": "DEBUG" if level == "trace" else level.upper(), "propagate": False}
    return config


def main() -> int:
    try:
        settings = Settings.from_env()
    except SettingsError as exc:
        print(f"smoothpath: bad setting: {exc}", file=sys.stderr)
        return 2
    uvicorn.run(
        "service.app:create_app",
        factory=True,
        host=settings.host,
        port=settings.port,
        workers=settings.workers,
        log_level=settings.log_level,
        log_config=log_config(settings.log_level),
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
