"""Strict JSON responses: orjson, numpy arrays natively, and never NaN/Infinity.

orjson writes NaN and +-Infinity as ``null``; a solver bug must never reach a
client as a silent ``null``.  :func:`check_finite` walks the content first
(floats one by one, numpy arrays with one vectorised ``np.isfinite``) and
raises :class:`NonFiniteOutputError`, which the error handlers turn into a 500
``internal_error``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import orjson
from starlette.responses import JSONResponse

__all__ = ["NonFiniteOutputError", "StrictJSONResponse", "check_finite", "dumps"]

_OPTIONS = orjson.OPT_SERIALIZE_NUMPY


class NonFiniteOutputError(RuntimeError):
    """The response content holds NaN or Infinity; ``where`` is its path."""

    def __init__(self, where: str) -> None:
        super().__init__(f"non-finite value in response at {where}")
        self.where = where


def check_finite(content: Any, where: str = "$") -> Any:
    """Return ``content`` ready for orjson, or raise :class:`NonFiniteOutputError`.

    Arrays that orjson cannot take as they are (not C-contiguous, or of an
    object dtype) are converted; the original containers are never mutated
    (a converted array means the enclosing dict/list is copied).
    """
    if isinstance(content, float):  # includes numpy.float64
        if not math.isfinite(content):
            raise NonFiniteOutputError(where)
        return content
    if isinstance(content, dict):
        out = None
        for key, value in content.items():
            checked = check_finite(value, f"{where}.{key}")
            if checked is not value:
                if out is None:
                    out = dict(content)
                out[key] = checked
        return content if out is None else out
    if isinstance(content, (list, tuple)):
        out_list = None
        for index, value in enumerate(content):
            checked = check_finite(value, f"{where}[{index}]")
            if checked is not value:
                if out_list is None:
                    out_list = list(content)
                out_list[index] = checked
        return content if out_list is None else out_list
    if isinstance(content, np.ndarray):
        kind = content.dtype.kind
        if kind in "fc":
            finite = np.isfinite(content)
            if not finite.all():
                first = np.argwhere(~finite)[0]
                raise NonFiniteOutputError(f"{where}[{', '.join(str(int(i)) for i in first)}]")
            if kind == "c":  # orjson has no complex numbers
                raise TypeError(f"complex array in response at {where}")
        elif kind == "O":
            return check_finite(content.tolist(), where)
        if not content.flags.c_contiguous:
            return np.ascontiguousarray(content)
        return content
    if isinstance(content, np.floating):  # float32, float16, ...
        if not np.isfinite(content):
            raise NonFiniteOutputError(where)
        return content
    return content


def dumps(content: Any) -> bytes:
    """Serialise ``content`` to JSON bytes, refusing NaN/Infinity anywhere."""
    return orjson.dumps(check_finite(content), option=_OPTIONS)


class StrictJSONResponse(JSONResponse):
    """The service's default response class (``application/json``)."""

    media_type = "application/json"

    def render(self, content: Any) -> bytes:
        return dumps(content)
