"""Typed results of the client: frozen dataclasses over the service's JSON, numpy arrays for the columns.

Every result keeps the answer it was read from as ``raw`` (fields the service adds later are
there before this module knows them).  Sample columns, guidance columns and per-item lists of
numbers are float64 numpy arrays; the rest are Python scalars, tuples and dicts.  The sample and
guidance columns are built on first access (:class:`PlanSamples`, :class:`Guidance`): a result
read for its length or word costs no array conversion.
"""

from __future__ import annotations

from dataclasses import FrozenInstanceError, dataclass, field
from typing import Any, TypeVar

import numpy as np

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
    "plan_result",
    "profile_result",
]


def _array(values: Any) -> np.ndarray:
    return np.asarray(values, dtype=float)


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

    __slots__ = ("_raw", "_arrays")
    _raw: dict[str, Any]
    _arrays: dict[str, np.ndarray]
    _COLUMNS: tuple[str, ...] = ()
    _OPTIONAL: tuple[str, ...] = ()

    def __init__(self, raw: dict[str, Any]) -> None:
        object.__setattr__(self, "_raw", raw)
        object.__setattr__(self, "_arrays", {})

    def _column(self, name: str) -> np.ndarray | None:
        arrays = self._arrays
        value = arrays.get(name)
        if value is None:
            values = self._raw.get(name)
            if values is None:
                if name in self._OPTIONAL:
                    return None
                raise KeyError(name)
            value = arrays[name] = np.asarray(values, dtype=float)
        return value

    def __setattr__(self, name: str, value: Any) -> None:
        raise FrozenInstanceError(f"cannot assign to field {name!r}")

    def __delattr__(self, name: str) -> None:
        raise FrozenInstanceError(f"cannot delete field {name!r}")

    def __len__(self) -> int:
        return len(self._raw[self._COLUMNS[0]])

    def __repr__(self) -> str:
        return f"{type(self).__name__}({len(self)} rows: {', '.join(n for n in self._COLUMNS if n in self._raw)})"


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
class PlanResult:
    """A /plan answer (or one item of a /plan/batch answer, with its ``index``)."""

    word: str
    length: float
    dubins: Dubins
    parameters: dict[str, float]
    segments: tuple[Segment, ...]
    turns: tuple[Turn, ...]
    waypoint_s: np.ndarray
    samples: PlanSamples | None
    guidance: Guidance | None
    checks: Checks
    solve_time_ms: float
    units: dict[str, str]
    frame: Frame | None = None
    index: int | None = None
    raw: dict[str, Any] = field(default_factory=dict, repr=False, compare=False)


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


def plan_result(a: dict[str, Any]) -> PlanResult:
    """A PlanResult from a /plan answer (or a /plan/batch result)."""
    samples = a.get("samples")
    if samples is not None:
        samples = PlanSamples(samples)
    g = a.get("guidance")
    guidance = None if g is None else Guidance(g)
    c = a["checks"]
    checks = Checks(
        c["end_position_error"],
        c["end_heading_error"],
        c["max_abs_curvature"],
        c["max_abs_curvature_rate"],
        c["max_abs_curvature_accel"],
        c["within_limits"],
        _array(c["waypoint_errors"]),
    )
    d = a["dubins"]
    return PlanResult(
        word=a["word"],
        length=a["length"],
        dubins=Dubins(d["word"], d["length"], _array(d["waypoint_headings"])),
        parameters=dict(a["parameters"]),
        segments=_segments(a["segments"]),
        turns=tuple(Turn(t["direction"], t["angle"], t["kind"], t["peak_curvature"]) for t in a["turns"]),
        waypoint_s=_array(a["waypoint_s"]),
        samples=samples,
        guidance=guidance,
        checks=checks,
        solve_time_ms=a["solve_time_ms"],
        units=dict(a["units"]),
        frame=_frame(a.get("frame")),
        index=a.get("index"),
        raw=a,
    )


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
