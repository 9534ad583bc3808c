"""Typed results of the client: read-only objects over the service's JSON, numpy arrays for the columns.

Every result keeps the answer it was read from as ``raw`` (fields the service adds later are
there before this module knows them).  Sample columns, guidance columns and per-item lists of
numbers are float64 numpy arrays (from lists of numbers; from the bytes of a binary-columns
answer's tail, the ``float64le-tail`` column encoding the client asks /plan for, where ``raw``
is the answer's JSON head, each column an ``{"offset", "count"}`` into the tail that the result
keeps beside it (:func:`binary_answer`); or from base64 float64 strings, the
``base64-float64le`` encoding); the rest are Python scalars,
tuples, dicts and frozen dataclasses (:class:`Segment`, :class:`Turn`, :class:`Checks`, ...).
A :class:`PlanResult` builds its members on first access, and its sample and guidance columns
(:class:`PlanSamples`, :class:`Guidance`) each on its own first access: a result read for its
length or word converts nothing, and a binary answer's columns are neither copied nor checked
until they are read (a column the tail does not hold raises SmoothpathError ``bad_response``
then).
"""

from __future__ import annotations

import binascii
import sys
from dataclasses import FrozenInstanceError, dataclass, field
from typing import Any, TypeVar

import numpy as np

from .errors import SmoothpathError

__all__ = [
    "Checks",
    "Dubins",
    "FamilyBranch",
    "Frame",
    "Guidance",
    "PlanResult",
    "PlanSamples",
    "ProfileResult",
    "ProfileSamples",
    "Segment",
    "Turn",
    "binary_answer",
    "plan_result",
    "profile_result",
]


def _array(values: Any) -> np.ndarray:
    return np.asarray(values, dtype=float)


def _column_array(values: Any) -> np.ndarray:
    """A column of a JSON answer as a float64 array: from a list of numbers, or from a base64 string
    of little-endian float64 (``base64-float64le``); a binary answer's are :func:`_tail_column`'s."""
    if isinstance(values, str):
        data = np.frombuffer(binascii.a2b_base64(values), "<f8")
        return data.copy() if _LITTLE else data.astype(float)  # writable, native byte order
    return np.asarray(values, dtype=float)


_LITTLE = sys.byteorder == "little"


def binary_answer(content: bytes, loads: Any) -> tuple[dict[str, Any], memoryview]:
    """A binary-columns /plan answer (``application/vnd.smoothpath.binary-columns``: a one-line
    JSON head, a line feed, the columns' float64 little-endian values) as its head (read by
    ``loads``) and its tail (the bytes after the line feed, not copied), which the head's sample
    and guidance columns (``{"offset", "count"}``: a byte offset into the tail and a count of
    values) refer to: the arguments of :class:`PlanResult`.  ValueError when the body has no
    JSON object for a head; the columns are checked when they are read (:func:`_tail_column`)."""
    end = content.find(b"\n")
    if end < 0:
        raise ValueError("no line feed after the head")
    head = loads(content[:end])
    if not isinstance(head, dict):
        raise ValueError("the head is not a JSON object")
    return head, memoryview(content)[end + 1 :]


def _tail_spot(tail: memoryview | bytes, spot: Any, name: str) -> tuple[int, int]:
    """(offset, count) of the column ``name`` of a binary answer, checked against its ``tail``."""
    try:
        offset, count = spot["offset"], spot["count"]
    except (TypeError, KeyError):
        raise _bad_column(name, "is not a column of the tail") from None
    if type(offset) is not int or type(count) is not int or offset < 0 or count < 0:
        raise _bad_column(name, "has a bad offset or count")
    if offset + 8 * count > len(tail):
        raise _bad_column(name, "ends past the tail")
    return offset, count


def _tail_column(tail: memoryview | bytes, spot: Any, name: str) -> np.ndarray:
    """The column ``name`` of a binary answer as a float64 array of its own (writable, native order)."""
    offset, count = _tail_spot(tail, spot, name)
    data = np.frombuffer(tail, "<f8", count, offset)
    return data.copy() if _LITTLE else data.astype(float)


def _bad_column(name: str, why: str) -> SmoothpathError:
    return SmoothpathError("bad_response", f"the answer does not decode: its column {name} {why}")


@dataclass(frozen=True)
class Segment:
    kind: str  # "line", "arc" or "transition"
    s0: float  # m
    length: float  # m
    curvature_start: float  # 1/m
    curvature_end: float  # 1/m
    c: float | None


@dataclass(frozen=True)
class Turn:
    direction: str  # "L" or "R"
    angle: float  # rad
    kind: str  # "large" or "small"
    peak_curvature: float  # 1/m


@dataclass(frozen=True)
class Dubins:
    word: str
    length: float
    waypoint_headings: np.ndarray


class _Columns:
    """Columns of equal length read from an answer's dict, each a float64 numpy array built on first
    access (a result whose columns are never read costs no conversion); frozen, like the dataclasses."""

    __slots__ = ("_arrays", "_raw", "_tail")
    _raw: dict[str, Any]
    _arrays: dict[str, np.ndarray]
    _tail: memoryview | bytes | None
    _COLUMNS: tuple[str, ...] = ()
    _OPTIONAL: tuple[str, ...] = ()

    def __init__(self, raw: dict[str, Any], tail: memoryview | bytes | None = None) -> None:
        object.__setattr__(self, "_raw", raw)
        object.__setattr__(self, "_arrays", {})
        object.__setattr__(self, "_tail", tail)  # a binary answer's tail, which raw's columns refer to

    def _column(self, name: str) -> np.ndarray | None:
        arrays = self._arrays
        value = arrays.get(name)
        if value is None:
            values = self._raw.get(name)
            if values is None:
                if name in self._OPTIONAL:
                    return None
                raise KeyError(name)
            tail = self._tail
            if tail is not None:  # a binary answer: every column is an {"offset", "count"} of the tail
                value = arrays[name] = _tail_column(tail, values, name)
            else:
                value = arrays[name] = _column_array(values)
        return value

    def __setattr__(self, name: str, value: Any) -> None:
        raise FrozenInstanceError(f"cannot assign to field {name!r}")

    def __delattr__(self, name: str) -> None:
        raise FrozenInstanceError(f"cannot delete field {name!r}")

    def __reduce__(self) -> tuple[Any, ...]:
        # pickle and copy rebuild it from its answer (the arrays are built again on first access):
        # the default would restore the slots by assignment, which a read-only object refuses
        return (type(self), (self._raw, _pickled(self._tail)))

    def __len__(self) -> int:
        name = self._COLUMNS[0]
        values = self._raw[name]
        tail = self._tail
        if tail is not None:
            return _tail_spot(tail, values, name)[1]
        if isinstance(values, str):  # base64 of 8 bytes per value: 4 characters per 3 bytes, "=" padding
            return (len(values) // 4 * 3 - values.count("=", -2)) // 8
        return len(values)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({len(self)} rows: {', '.join(n for n in self._COLUMNS if n in self._raw)})"


def _pickled(tail: memoryview | bytes | None) -> bytes | None:
    """A tail as pickle takes it (a memoryview it does not)."""
    return tail if tail is None or type(tail) is bytes else bytes(tail)


_C = TypeVar("_C", bound=_Columns)


def _columns(cls: type[_C]) -> type[_C]:
    """Give a _Columns subclass one read-only property per column."""
    for name in (*cls._COLUMNS, *cls._OPTIONAL):

        def column(self: _Columns, name: str = name) -> np.ndarray | None:
            return self._column(name)

        setattr(cls, name, property(column, doc=f"The {name} column (float64)."))
    return cls


@_columns
class PlanSamples(_Columns):
    """The sampled path of /plan: columns of equal length (``s``, ``x``, ``y`` in m, ``heading`` in
    rad, ``curvature``, ``curvature_rate``, ``curvature_accel``); ``lat``, ``lon`` (deg) and
    ``course`` (deg clockwise from true north) in the wgs84 frame, else None.  Each is a float64
    numpy array, built from the answer on first access."""

    __slots__ = ()
    _COLUMNS = ("s", "x", "y", "heading", "curvature", "curvature_rate", "curvature_accel")
    _OPTIONAL = ("lat", "lon", "course")


@_columns
class _GuidanceColumns(_Columns):
    __slots__ = ()
    _COLUMNS = ("t", "turn_rate", "lateral_accel", "lateral_jerk")


class Guidance(_GuidanceColumns):
    """The time law of /plan: ``speed`` (m/s), ``duration`` (s), ``cost`` (dict), and the columns
    ``t`` (s), ``turn_rate``, ``lateral_accel``, ``lateral_jerk`` (float64 numpy arrays, built on
    first access)."""

    __slots__ = ()

    @property
    def speed(self) -> float:
        return self._raw["speed"]

    @property
    def duration(self) -> float:
        return self._raw["duration"]

    @property
    def cost(self) -> dict[str, float]:
        return dict(self._raw["cost"])


@dataclass(frozen=True)
class Checks:
    end_position_error: float
    end_heading_error: float
    max_abs_curvature: float
    max_abs_curvature_rate: float
    max_abs_curvature_accel: float
    within_limits: bool
    waypoint_errors: np.ndarray


@dataclass(frozen=True)
class Frame:
    """The plane a wgs84 request was planned in."""

    name: str
    projection: str  # PROJ string
    centre: tuple[float, float]  # (lat, lon), deg
    half_width: float  # m
    max_half_width: float  # m
    scale_error_bound: float
    max_scale_error: float
    start: tuple[float, float, float]  # (x, y, heading) in the plane
    goal: tuple[float, float, float]
    waypoints: np.ndarray  # (n, 2): x, y in the plane


@dataclass(frozen=True)
class ProfileSamples:
    s: np.ndarray
    curvature: np.ndarray
    curvature_rate: np.ndarray
    curvature_accel: np.ndarray
    x: np.ndarray
    y: np.ndarray
    heading: np.ndarray

    def __len__(self) -> int:
        return int(self.s.size)


@dataclass(frozen=True)
class FamilyBranch:
    x: np.ndarray
    y: np.ndarray
    heading: np.ndarray
    angle: np.ndarray


@dataclass(frozen=True)
class ProfileResult:
    """A /profile answer."""

    parameters: dict[str, float]
    maxima: dict[str, float]
    samples: ProfileSamples
    end_pose: tuple[float, float, float]
    segments: tuple[Segment, ...]
    turn: dict[str, Any] | None
    family: dict[str, FamilyBranch] | None
    units: dict[str, str]
    raw: dict[str, Any] = field(default_factory=dict, repr=False, compare=False)


def _segments(items: list[dict[str, Any]]) -> tuple[Segment, ...]:
    return tuple(
        Segment(g["kind"], g["s0"], g["length"], g["curvature_start"], g["curvature_end"], g.get("c")) for g in items
    )


def _frame(f: dict[str, Any] | None) -> Frame | None:
    if f is None:
        return None
    pose = lambda p: (p["x"], p["y"], p["heading"])  # noqa: E731
    vias = np.array([[w["x"], w["y"]] for w in f.get("waypoints", ())], dtype=float).reshape(-1, 2)
    return Frame(
        f["name"],
        f["projection"],
        (f["centre"]["lat"], f["centre"]["lon"]),
        f["half_width"],
        f["max_half_width"],
        f["scale_error_bound"],
        f["max_scale_error"],
        pose(f["start"]),
        pose(f["goal"]),
        vias,
    )


def _checks(c: dict[str, Any]) -> Checks:
    return Checks(
        c["end_position_error"],
        c["end_heading_error"],
        c["max_abs_curvature"],
        c["max_abs_curvature_rate"],
        c["max_abs_curvature_accel"],
        c["within_limits"],
        _array(c["waypoint_errors"]),
    )


def _dubins(d: dict[str, Any]) -> Dubins:
    return Dubins(d["word"], d["length"], _array(d["waypoint_headings"]))


def _turns(items: list[dict[str, Any]]) -> tuple[Turn, ...]:
    return tuple(Turn(t["direction"], t["angle"], t["kind"], t["peak_curvature"]) for t in items)


class PlanResult:
    """A /plan answer (or one item of a /plan/batch answer, with its ``index``), read-only.

    Its members are built from the answer (``raw``) on first access and kept: ``word``,
    ``length`` (m), ``dubins`` (:class:`Dubins`), ``parameters``, ``segments`` and ``turns``
    (tuples of :class:`Segment`, :class:`Turn`), ``waypoint_s`` (float64 array, m), ``samples``
    (:class:`PlanSamples` or None), ``guidance`` (:class:`Guidance` or None), ``checks``
    (:class:`Checks`), ``solve_time_ms``, ``units``, ``frame`` (:class:`Frame`, wgs84 only, else
    None) and ``index`` (batch items, else None): reading a plan's length costs no segment or
    column conversion.  ``tail``: the columns' bytes of a binary-columns answer, which ``raw`` (its
    head) refers to (:func:`binary_answer`).  Two results are equal when their answers and indices are."""

    __slots__ = ("_built", "_tail", "raw")
    raw: dict[str, Any]
    _built: dict[str, Any]
    _tail: memoryview | bytes | None
    #: The answer's members every PlanResult needs.
    REQUIRED = frozenset({"word", "length", "dubins", "parameters", "segments", "turns", "checks", "units"})
    _BUILD: dict[str, tuple[str, Any]] = {
        "dubins": ("dubins", _dubins),
        "parameters": ("parameters", dict),
        "segments": ("segments", lambda v: _segments(v)),
        "turns": ("turns", _turns),
        "waypoint_s": ("waypoint_s", _array),
        "checks": ("checks", _checks),
        "units": ("units", dict),
        "frame": ("frame", lambda v: _frame(v)),
    }

    def __init__(self, raw: dict[str, Any], tail: memoryview | bytes | None = None) -> None:
        if not raw.keys() >= self.REQUIRED:
            raise KeyError(f"not a /plan answer: no {', '.join(sorted(self.REQUIRED - raw.keys()))}")
        object.__setattr__(self, "raw", raw)
        object.__setattr__(self, "_built", {})
        object.__setattr__(self, "_tail", tail)

    def _group(self, name: str, cls: type[_C]) -> _C | None:
        """The samples or guidance block (``name``) as ``cls`` over the same tail, or None."""
        built = self._built
        if name in built:
            return built[name]
        raw = self.raw.get(name)
        value = built[name] = None if raw is None else cls(raw, self._tail)
        return value

    def _member(self, name: str) -> Any:
        built = self._built
        if name in built:
            return built[name]
        key, build = self._BUILD[name]
        value = built[name] = build(self.raw.get(key))
        return value

    @property
    def word(self) -> str:
        return self.raw["word"]

    @property
    def length(self) -> float:
        return self.raw["length"]

    @property
    def solve_time_ms(self) -> float:
        return self.raw.get("solve_time_ms", 0.0)

    @property
    def index(self) -> int | None:
        return self.raw.get("index")

    @property
    def dubins(self) -> Dubins:
        return self._member("dubins")

    @property
    def parameters(self) -> dict[str, float]:
        return self._member("parameters")

    @property
    def segments(self) -> tuple[Segment, ...]:
        return self._member("segments")

    @property
    def turns(self) -> tuple[Turn, ...]:
        return self._member("turns")

    @property
    def waypoint_s(self) -> np.ndarray:
        return self._member("waypoint_s")

    @property
    def samples(self) -> PlanSamples | None:
        return self._group("samples", PlanSamples)

    @property
    def guidance(self) -> Guidance | None:
        return self._group("guidance", Guidance)

    @property
    def checks(self) -> Checks:
        return self._member("checks")

    @property
    def units(self) -> dict[str, str]:
        return self._member("units")

    @property
    def frame(self) -> Frame | None:
        return self._member("frame")

    def __setattr__(self, name: str, value: Any) -> None:
        raise FrozenInstanceError(f"cannot assign to field {name!r}")

    def __delattr__(self, name: str) -> None:
        raise FrozenInstanceError(f"cannot delete field {name!r}")

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, PlanResult):
            return NotImplemented
        return self.raw == other.raw and self._tail == other._tail

    def __reduce__(self) -> tuple[Any, ...]:
        # pickle and copy rebuild it from its answer, as _Columns does
        return (type(self), (self.raw, _pickled(self._tail)))

    __hash__ = None  # type: ignore[assignment]  # equal by their answers, which are dicts

    def __repr__(self) -> str:
        samples = self.raw.get("samples")
        rows = "" if samples is None else f", samples={len(self.samples)} rows"  # type: ignore[arg-type]
        index = "" if self.index is None else f", index={self.index}"
        return f"PlanResult(word={self.word!r}, length={self.length!r}{rows}{index})"


def plan_result(a: dict[str, Any], tail: memoryview | bytes | None = None) -> PlanResult:
    """A PlanResult from a /plan answer (or a /plan/batch result); ``tail`` as :class:`PlanResult` takes it."""
    return PlanResult(a, tail)


def profile_result(a: dict[str, Any]) -> ProfileResult:
    """A ProfileResult from a /profile answer."""
    s = a["samples"]
    samples = ProfileSamples(
        *(_array(s[k]) for k in ("s", "curvature", "curvature_rate", "curvature_accel", "x", "y", "heading"))
    )
    family = a.get("family")
    if family is not None:
        family = {
            name: FamilyBranch(*(_array(b[k]) for k in ("x", "y", "heading", "angle"))) for name, b in family.items()
        }
    e = a["end_pose"]
    return ProfileResult(
        dict(a["parameters"]),
        dict(a["maxima"]),
        samples,
        (e["x"], e["y"], e["heading"]),
        _segments(a["segments"]),
        a.get("turn"),
        family,
        dict(a["units"]),
        raw=a,
    )
