"""The ``smoothpath`` console script.

``smoothpath serve`` runs the HTTP service exactly as ``python -m smoothpath.service`` does
(uvicorn; host, port, workers and the rest from the ``SMOOTHPATH_*`` environment, see
docs/operations.md); ``--host``, ``--port`` and ``--workers`` override those three.
``smoothpath --version`` prints the version.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence

from . import __version__

__all__ = ["main"]


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="smoothpath", description="Smooth Dubins path planning service.")
    parser.add_argument("--version", action="version", version=f"smoothpath {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    serve = commands.add_parser("serve", help="serve the HTTP API (settings from SMOOTHPATH_* variables)")
    serve.add_argument("--host", help="address to listen on (SMOOTHPATH_HOST, default 127.0.0.1)")
    serve.add_argument("--port", help="TCP port (SMOOTHPATH_PORT, default 8000)")
    serve.add_argument("--workers", help="worker processes (SMOOTHPATH_WORKERS, default 1)")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the process exit status."""
    args = _parser().parse_args(argv)
    if args.command == "serve":
        for name in ("host", "port", "workers"):
            value = getattr(args, name)
            if value is not None:
                os.environ[f"SMOOTHPATH_{name.upper()}"] = str(value)
        from .service.__main__ import main as serve

        return serve()
    return 2  # pragma: no cover - argparse rejects unknown commands


if __name__ == "__main__":
    sys.exit(main())
