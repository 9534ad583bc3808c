"""Strict JSON responses: orjson, numpy arrays natively, and never NaN/Infinity.

orjson writes NaN and +-Infinity as ``null``; a solver bug must never reach a
client as a silent ``null``.  :func:`check_finite` walks the content first
and raises :class:`NonFiniteOutputError`, which the error handlers turn into a
500 ``internal_error``.

The walk is in two passes so that the common case costs little (a /plan answer
holds a dozen arrays and ~100 other values): a quick pass that builds nothing
(a float array is finite iff its dot product with itself is: one BLAS call,
NaN and Infinity propagate, and an overflow to Infinity only sends the array to
the second pass), and, only when it finds something, the full pass, which
names the place of the first non-finite value (``$.samples.y[2]``) with one
vectorised ``np.isfinite`` per array, and converts the arrays orjson cannot
take as they are.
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
    with np.errstate(over="ignore", invalid="ignore"):  # a dot product that overflows is only "unsure"
        plain = _plainly_finite(content)
    return content if plain else _checked(content, where)


_isfinite = math.isfinite


def _plainly_finite(content: Any) -> bool:
    """True if every number in ``content`` is finite and orjson takes it as it is; False when
    unsure (then :func:`_checked` decides, and names the place)."""
    kind = type(content)
    if kind is dict:
        values: Any = content.values()
    elif kind is list or kind is tuple:
        values = content
    else:
        return _plain_leaf(content, kind)
    for value in values:
        kind = type(value)
        if kind is float:
            if not _isfinite(value):
                return False
        elif kind is str or kind is int or kind is bool or value is None:
            continue
        elif kind is dict or kind is list or kind is tuple:
            if not _plainly_finite(value):
                return False
        elif not _plain_leaf(value, kind):
            return False
    return True


def _plain_leaf(value: Any, kind: type) -> bool:
    if kind is float or kind is np.float64:
        return _isfinite(value)
    if kind is np.ndarray:
        if not value.flags.c_contiguous:
            return False
        dtype = value.dtype.kind
        if dtype == "f":
            flat = value if value.ndim == 1 else value.reshape(-1)
            return _isfinite(flat.dot(flat))  # NaN/Inf propagate; an overflow only means "unsure"
        return dtype in "iub"
    return kind is str or kind is int or kind is bool or value is None


def _checked(content: Any, where: str) -> Any:
    """The full walk of :func:`check_finite` (with the place of each value)."""
    if isinstance(content, float):  # includes numpy.float64
        if not math.isfinite(content):
            raise NonFiniteOutputError(where)
        return content
    if isinstance(content, dict):
        out = None
        for key, value in content.items():
            checked = _checked(value, f"{where}.{key}")
            if checked is not value:
                if out is None:
                    out = dict(content)
                out[key] = checked
        return content if out is None else out
    if isinstance(content, (list, tuple)):
        out_list = None
        for index, value in enumerate(content):
            checked = _checked(value, f"{where}[{index}]")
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
            return _checked(content.tolist(), where)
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
