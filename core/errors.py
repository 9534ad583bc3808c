"""Errors raised by the core solver.

The tree is deliberately small:

- :class:`CoreError` -- base of every error the core raises on purpose.
  ``code`` is a stable machine-readable string, ``field`` names the offending
  request field (dotted path) when one can be named.
- :class:`InvalidInput` -- the caller's input cannot be planned with (a bound
  that makes no sense, a number so extreme that the answer cannot be
  represented, a sampling request that would exceed the cap).  Maps to 422.
- :class:`NoPath` (an ``InvalidInput``) -- no path keeps the requested clearance from the
  obstacles and the keep-in boundary (``core.planners.obstacles``); code ``no_path``, 422.
- :class:`SolverFailure` -- the solver could not produce an answer that meets
  its own accuracy checks.  This is a bug, never a property of the input, and
  maps to 500 after being logged with the request.
"""

from __future__ import annotations

__all__ = ["CoreError", "InvalidInput", "NoPath", "SolverFailure"]


class CoreError(Exception):
    """Base class of the core's deliberate errors."""

    code = "core_error"

    def __init__(self, field: str | None, message: str) -> None:
        super().__init__(f"{field}: {message}" if field else message)
        self.field = field
        self.message = message


class InvalidInput(CoreError):
    """Input that is well-formed but cannot be planned with; names the field."""

    code = "invalid_input"


class NoPath(InvalidInput):
    """No path keeps the requested clearance (obstacles, keep-in) within the solve budget;
    the message says what blocked it, ``field`` names the obstacle field at fault."""

    code = "no_path"


class SolverFailure(CoreError):
    """The solver failed its own accuracy checks (a bug, not bad input)."""

    code = "solver_failure"
