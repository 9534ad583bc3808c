"""The one exception type of the client: every failure, the service's or the connection's."""

from __future__ import annotations

from typing import Any

__all__ = ["SmoothpathError", "CLIENT_CODES"]

#: Codes the client itself gives (the service's own are in its OpenAPI document: invalid_input,
#: limit_exceeded, unauthorized, busy, over_budget, not_ready, solver_failure, internal_error, ...).
CLIENT_CODES = {
    "timeout": "the request took longer than the client's time-out",
    "network_error": "the service could not be reached, or dropped the connection",
    "bad_response": "the service answered something that is not its JSON",
}


class SmoothpathError(Exception):
    """An error answer of the service (its ``code``, ``field`` and ``message``), or a failure to reach
    it (``code`` one of :data:`CLIENT_CODES`).

    Attributes: ``code`` (stable, machine-readable), ``field`` (dotted path of the offending field, or
    None), ``message``, ``status`` (HTTP status, None without an answer), ``detail`` (the per-field
    errors of a 422), ``request_id`` (the answer's X-Request-ID), ``retry_after`` (s, from a 503),
    ``index`` (the item's position, for an item of :meth:`Client.plan_batch`).
    """

    def __init__(
        self,
        code: str,
        message: str,
        field: str | None = None,
        *,
        status: int | None = None,
        detail: Any = None,
        request_id: str | None = None,
        retry_after: float | None = None,
        index: int | None = None,
    ) -> None:
        super().__init__(f"{code}: {message}")
        self.code = code
        self.message = message
        self.field = field
        self.status = status
        self.detail = detail
        self.request_id = request_id
        self.retry_after = retry_after
        self.index = index

    def __repr__(self) -> str:
        return (
            f"SmoothpathError(code={self.code!r}, field={self.field!r}, message={self.message!r}, "
            f"status={self.status!r}" + (f", index={self.index}" if self.index is not None else "") + ")"
        )

    def __eq__(self, other: object) -> bool:
        return isinstance(other, SmoothpathError) and (
            self.code,
            self.field,
            self.message,
            self.status,
            self.index,
        ) == (other.code, other.field, other.message, other.status, other.index)

    __hash__ = Exception.__hash__

    def __reduce__(self) -> tuple[Any, ...]:
        # pickle and copy (an error raised in a process pool's worker, say): Exception's own would
        # call the class with its one message argument; the attributes are the state
        return (type(self), (self.code, self.message, self.field), dict(self.__dict__))
