"""Typed results of the client: frozen dataclasses over the service's JSON, numpy arrays for the columns.

Every result keeps the answer it was read from as ``raw`` (fields the service adds later are
there before this module knows them).  Sample columns, guidance columns and per-item lists of
numbers are float64 numpy arrays; the rest are Python scalars, tuples and dicts.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = [
    "Checks", "Dubins", "FamilyBranch", "Frame", "Guidance", "PlanResult", "PlanSamples", "ProfileResult",
    "ProfileSamples", "Segment", "Turn", "plan_result", "profile_result",
]


def _array(values: Any) -> np.ndarray:
    return np.asarray(values, dtype=float)


@dataclass(frozen=True)
class Segment:
    kind: str                 # "line", "arc" or "transition"
    s0: float                 # m
    length: float             # m
    curvature_start: float    # 1/m
    curvature_end: float      # 1/m
    c: float | None


@dataclass(frozen=True)
class Turn:
    direction: str            # "L" or "R"
    angle: float              # rad
    kind: str                 # "large" or "small"
    peak_curvature: float     # 1/m


@dataclass(frozen=True)
class Dubins:
    word: str
    length: float
    waypoint_headings: np.ndarray


@dataclass(frozen=True)
class PlanSamples:
    """The sampled path of /plan: columns of equal length (m, rad, 1/m, ...); ``lat``, ``lon``
    (deg) and ``course`` (deg clockwise from true north) in the wgs84 frame, else None."""

    s: np.ndarray
    x: np.ndarray
    y: np.ndarray
    heading: np.ndarray
    curvature: np.ndarray
    curvature_rate: np.ndarray
    curvature_accel: np.ndarray
    lat: np.ndarray | None = None
    lon: np.ndarray | None = None
    course: np.ndarray | None = None

    def __len__(self) -> int:
        return int(self.s.size)


@dataclass(frozen=True)
class Guidance:
    speed: float              # m/s
    duration: float           # s
    t: np.ndarray
    turn_rate: np.ndarray
    lateral_accel: np.ndarray
    lateral_jerk: np.ndarray
    cost: dict[str, float]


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
    projection: str           # PROJ string
    centre: tuple[float, float]   # (lat, lon), deg
    half_width: float         # m
    max_half_width: float     # m
    scale_error_bound: float
    max_scale_error: float
    start: tuple[float, float, float]   # (x, y, heading) in the plane
    goal: tuple[float, float, float]
    waypoints: np.ndarray     # (n, 2): x, y in the plane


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


_PLAN_COLUMNS = ("s", "x", "y", "heading", "curvature", "curvature_rate", "curvature_accel")
_GEO_COLUMNS = ("lat", "lon", "course")
_GUIDANCE_COLUMNS = ("t", "turn_rate", "lateral_accel", "lateral_jerk")


def _segments(items: list[dict[str, Any]]) -> tuple[Segment, ...]:
    return tuple(Segment(g["kind"], g["s0"], g["length"], g["curvature_start"], g["curvature_end"], g.get("c"))
                 for g in items)


def _frame(f: dict[str, Any] | None) -> Frame | None:
    if f is None:
        return None
    pose = lambda p: (p["x"], p["y"], p["heading"])  # noqa: E731
    vias = np.array([[w["x"], w["y"]] for w in f.get("waypoints", ())], dtype=float).reshape(-1, 2)
    return Frame(f["name"], f["projection"], (f["centre"]["lat"], f["centre"]["lon"]), f["half_width"],
                 f["max_half_width"], f["scale_error_bound"], f["max_scale_error"], pose(f["start"]),
                 pose(f["goal"]), vias)


def plan_result(a: dict[str, Any]) -> PlanResult:
    """A PlanResult from a /plan answer (or a /plan/batch result)."""
    samples = a.get("samples")
    if samples is not None:
        geo = {k: _array(samples[k]) for k in _GEO_COLUMNS if k in samples}
        samples = PlanSamples(*(_array(samples[k]) for k in _PLAN_COLUMNS), **geo)
    g = a.get("guidance")
    guidance = None if g is None else Guidance(g["speed"], g["duration"], *(_array(g[k]) for k in _GUIDANCE_COLUMNS),
                                               dict(g["cost"]))
    c = a["checks"]
    checks = Checks(c["end_position_error"], c["end_heading_error"], c["max_abs_curvature"],
                    c["max_abs_curvature_rate"], c["max_abs_curvature_accel"], c["within_limits"],
                    _array(c["waypoint_errors"]))
    d = a["dubins"]
    return PlanResult(
        word=a["word"], length=a["length"], dubins=Dubins(d["word"], d["length"], _array(d["waypoint_headings"])),
        parameters=dict(a["parameters"]), segments=_segments(a["segments"]),
        turns=tuple(Turn(t["direction"], t["angle"], t["kind"], t["peak_curvature"]) for t in a["turns"]),
        waypoint_s=_array(a["waypoint_s"]), samples=samples, guidance=guidance, checks=checks,
        solve_time_ms=a["solve_time_ms"], units=dict(a["units"]), frame=_frame(a.get("frame")),
        index=a.get("index"), raw=a)


def profile_result(a: dict[str, Any]) -> ProfileResult:
    """A ProfileResult from a /profile answer."""
    s = a["samples"]
    samples = ProfileSamples(*(_array(s[k]) for k in ("s", "curvature", "curvature_rate", "curvature_accel", "x", "y",
                                                      "heading")))
    family = a.get("family")
    if family is not None:
        family = {name: FamilyBranch(*(_array(b[k]) for k in ("x", "y", "heading", "angle")))
                  for name, b in family.items()}
    e = a["end_pose"]
    return ProfileResult(dict(a["parameters"]), dict(a["maxima"]), samples, (e["x"], e["y"], e["heading"]),
                         _segments(a["segments"]), a.get("turn"), family, dict(a["units"]), raw=a)
