"""Request and response models of POST /plan (two poses, optionally via points).

Validation of shape, finiteness and ranges lives here; physical feasibility is
the core's (it raises ``InvalidInput`` naming the field).  Responses are built
as plain dicts for speed; these models document them in the OpenAPI contract.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator
from pydantic_core import PydanticCustomError

from .obstacle_schemas import MAX_CLEARANCE, MAX_OBSTACLES, GeoPolygon, Obstacle
from .schemas import Limits, PositiveFinite, Sampling, Segment, Shape, Units
from .settings import MAX_WAYPOINTS_LIMIT, Settings

__all__ = ["PlanRequest", "PlanResponse", "MAX_COORDINATE", "MAX_WAYPOINTS", "WORD_CHOICES", "OBSTACLE_FIELDS"]

#: Largest |x|, |y| accepted (m); beyond it float64 cannot carry 1e-9 accuracy.
MAX_COORDINATE = 1e9
#: Largest |heading| accepted (rad).
MAX_HEADING = 1e6
#: Most via points the schema accepts; the server's max_waypoints (SMOOTHPATH_MAX_WAYPOINTS) may lower it.
MAX_WAYPOINTS = MAX_WAYPOINTS_LIMIT
#: Largest speed accepted (m/s).
MAX_SPEED = 1e4

WORD_CHOICES = ("LSL", "RSR", "LSR", "RSL", "LRL", "RLR")
Word = Literal["LSL", "RSR", "LSR", "RSL", "LRL", "RLR"]
Coordinate = Annotated[float, Field(ge=-MAX_COORDINATE, le=MAX_COORDINATE, allow_inf_nan=False)]
Heading = Annotated[float, Field(ge=-MAX_HEADING, le=MAX_HEADING, allow_inf_nan=False)]
Clearance = Annotated[float, Field(ge=0, le=MAX_CLEARANCE, allow_inf_nan=False)]

_OBSTACLES_DOC = (
    "No-go zones: GeoJSON geometry objects of type Polygon or MultiPolygon (RFC 7946 rings: closed, at "
    "least 4 positions [x, y] in metres of the request's frame, the exterior first, then holes). Every "
    "point of the path keeps at least `clearance` from each of them. At most the server's max_obstacles "
    f"(SMOOTHPATH_MAX_OBSTACLES, default {Settings().max_obstacles}) and max_obstacle_vertices positions in all "
    f"(SMOOTHPATH_MAX_OBSTACLE_VERTICES, default {Settings().max_obstacle_vertices}): more is a 422 "
    "limit_exceeded. See docs/obstacles.md."
)
_KEEP_IN_DOC = (
    "A GeoJSON Polygon the whole path stays inside, at least `clearance` from its boundary (holes are no-go zones)."
)
_CLEARANCE_DOC = (
    f"Distance (m) every point of the path keeps from every obstacle and from the keep_in "
    f"boundary, 0 <= clearance <= {MAX_CLEARANCE:g}; default 0 (the path may not enter them). "
    "Without obstacles and keep_in it has no effect."
)


class _Request(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, frozen=True)


class Pose(_Request):
    """A pose: position (m) and heading (rad, counter-clockwise from +x)."""

    x: Coordinate = Field(description=f"x (m), |x| <= {MAX_COORDINATE:g}.")
    y: Coordinate = Field(description=f"y (m), |y| <= {MAX_COORDINATE:g}.")
    heading: Heading = Field(description="Heading (rad), counter-clockwise from +x.")


class Point(_Request):
    """A via point (m); its heading is free."""

    x: Coordinate = Field(description="x (m).")
    y: Coordinate = Field(description="y (m).")


class Comfort(_Request):
    """Comfort limits that cap the constant speed of the guidance law."""

    max_lateral_accel: PositiveFinite | None = Field(None, description="Largest |v^2 kappa| (m/s^2).")
    max_lateral_jerk: PositiveFinite | None = Field(None, description="Largest |v^3 dkappa/ds| (m/s^3).")


class PlanRequest(_Request):
    """Plan a smooth path from start to goal (zero curvature at both), optionally through via points."""

    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {
                    "start": {"x": 10.0, "y": 0.0, "heading": 0.5235987755982988},
                    "goal": {"x": 0.0, "y": 10.0, "heading": 1.0471975511965976},
                    "limits": {"max_curvature": 1.0, "max_curvature_rate": 1.0},
                    "sampling": {"count": 5},
                },
                {
                    "start": {"x": 10.0, "y": 0.0, "heading": 0.5235987755982988},
                    "goal": {"x": 0.0, "y": 10.0, "heading": 1.0471975511965976},
                    "limits": {"max_curvature": 1.0, "max_curvature_rate": 1.0, "max_curvature_accel": 10.0},
                    "shape": {"family": "ramp", "c": "auto"},
                    "sampling": {"count": 5},
                },
            ]
        }
    )

    start: Pose = Field(description="Start pose; the path starts here with zero curvature.")
    goal: Pose = Field(description="Goal pose; the path ends exactly here with zero curvature.")
    waypoints: list[Point] = Field(
        default_factory=list,
        max_length=MAX_WAYPOINTS,
        description=(
            "Via points crossed exactly, in order; headings free. At most the server's max_waypoints "
            f"(SMOOTHPATH_MAX_WAYPOINTS, default {Settings().max_waypoints}; never more than {MAX_WAYPOINTS}): "
            "a route costs up to ~0.2 s of CPU per via point, and more is a 422 limit_exceeded naming "
            "`waypoints`."
        ),
    )
    limits: Limits = Field(description="Curvature bounds.")
    shape: Shape = Field(
        default_factory=Shape,  # type: ignore[arg-type]  # pydantic's Field overloads; Shape() takes no argument
        description='Transition shape; default {"family": "bump", "c": "auto"}.',
    )
    speed: Annotated[float, Field(gt=0, le=MAX_SPEED, allow_inf_nan=False)] = Field(
        1.0, description=f"Constant speed of the guidance law (m/s), 0 < speed <= {MAX_SPEED:g}."
    )
    comfort: Comfort | None = Field(None, description="Comfort limits; the speed is lowered to meet them.")
    sampling: Sampling | None = Field(None, description="Sampling; default 200 evenly spaced samples.")
    words: list[Word] | None = Field(
        None, min_length=1, max_length=6, description='Restrict the candidate words of each leg (e.g. ["LSL", "RSR"]).'
    )
    frame: Literal["local"] = Field(
        "local",
        description=(
            "Coordinates of the request: `local` (default), a plane in metres with headings in rad "
            "counter-clockwise from +x; `wgs84` takes longitude/latitude and courses instead (see "
            "GeoPlanRequest, docs/geographic.md)."
        ),
    )
    obstacles: list[Obstacle] | None = Field(None, max_length=MAX_OBSTACLES, description=_OBSTACLES_DOC)
    keep_in: GeoPolygon | None = Field(None, description=_KEEP_IN_DOC)
    clearance: Clearance = Field(0.0, description=_CLEARANCE_DOC)

    @field_validator("words")
    @classmethod
    def _unique(cls, value):
        if value is not None and len(set(value)) != len(value):
            raise PydanticCustomError("unique", "words must not repeat")
        return value


#: The request fields of the world (shared by /plan/batch at its top level).
OBSTACLE_FIELDS = ("obstacles", "keep_in", "clearance")


class _Response(BaseModel):
    model_config = ConfigDict(extra="forbid")


class DubinsRef(_Response):
    word: str = Field(description="Word of the shortest (discontinuous) Dubins path; for routes, concatenated.")
    length: float = Field(description="Its length (m): a lower bound of `length`.")
    waypoint_headings: list[float] = Field(
        description="Via-point headings of the reference (rad); empty without via points."
    )


class PlanParameters(_Response):
    c: float = Field(description="Effective shape number c (also when 'auto' was asked).")
    transition_length: float = Field(description="Length of the full-amplitude 0 -> max_curvature transition (m).")
    max_curvature: float = Field(description="Curvature limit in force (1/m).")
    max_curvature_rate: float = Field(
        description="Rate limit in force (1/m^2); if omitted, what the transition implies."
    )
    max_curvature_accel: float | None = Field(
        description=(
            "Acceleration limit in force (1/m^3); if omitted, what the transition implies: null when that is "
            "unbounded (family ramp without max_curvature_accel: the clothoid limit)."
        )
    )
    family: Literal["ramp"] | None = Field(None, description="'ramp' when shape.family is ramp (only then present).")
    ramp_length: float | None = Field(
        None, description="Ramps only: the ramp length r of the full-amplitude transition (m); 0 is the clothoid limit."
    )
    curvature_accel_bounded: bool | None = Field(
        None,
        description=(
            "Ramps only: false when the curvature acceleration is unbounded (no max_curvature_accel: "
            "every transition is a clothoid, whose d^2 kappa/ds^2 is a Dirac impulse at its joints); "
            "max_curvature_accel and checks.max_abs_curvature_accel are then null."
        ),
    )


class TurnOut(_Response):
    direction: Literal["L", "R"] = Field(description="Turn direction.")
    angle: float = Field(description="Signed heading change (rad).")
    kind: Literal["large", "small"] = Field(description="large: reaches max_curvature; small: lower peak.")
    peak_curvature: float = Field(description="Peak |curvature| (1/m).")


class PlanSamples(_Response):
    s: list[float] = Field(description="Arc length (m); first 0, last the path length.")
    x: list[float] = Field(description="x (m).")
    y: list[float] = Field(description="y (m).")
    heading: list[float] = Field(description="Heading (rad), continuous (not wrapped).")
    curvature: list[float] = Field(description="Curvature (1/m).")
    curvature_rate: list[float] = Field(description="d curvature / ds (1/m^2).")
    curvature_accel: list[float] = Field(description="d^2 curvature / ds^2 (1/m^3).")


class Cost(_Response):
    lateral_accel_squared: float = Field(description="Integral over time of (v^2 kappa)^2 (m^2/s^3).")
    lateral_jerk_squared: float = Field(description="Integral over time of (v^3 dkappa/ds)^2 (m^2/s^5).")
    turn_rate_squared: float = Field(description="Integral over time of (v kappa)^2 (rad^2/s).")
    duration: float = Field(description="Travel time at the guidance speed (s).")


class Guidance(_Response):
    speed: float = Field(description="Constant speed used (m/s): `speed`, lowered by `comfort` if given.")
    duration: float = Field(description="length / speed (s).")
    t: list[float] = Field(description="Time of each sample (s).")
    turn_rate: list[float] = Field(description="v * kappa (rad/s).")
    lateral_accel: list[float] = Field(description="v^2 * kappa (m/s^2).")
    lateral_jerk: list[float] = Field(description="v^3 * dkappa/ds (m/s^3).")
    cost: Cost = Field(description="Terms of the paper's Eq. (6) for this path and speed.")


class Checks(_Response):
    end_position_error: float = Field(description="Distance from the re-integrated end to the goal (m).")
    end_heading_error: float = Field(description="Heading error at the end, wrapped (rad).")
    max_abs_curvature: float = Field(description="True max |kappa| over the segments (1/m).")
    max_abs_curvature_rate: float = Field(description="True max |dkappa/ds| (1/m^2).")
    max_abs_curvature_accel: float | None = Field(
        description=(
            "True max |d^2kappa/ds^2| (1/m^3); null when it is unbounded (see parameters.curvature_accel_bounded)."
        )
    )
    within_limits: bool = Field(description="All maxima within the limits in force.")
    waypoint_errors: list[float] = Field(
        description="Distance from each via point to the re-integrated path pose at its waypoint_s (m)."
    )
    min_clearance: float | None = Field(
        None,
        description=(
            "Certified lower bound (m) of the distance from the whole continuous path to the obstacles and the "
            "keep_in boundary (never above the true minimum; docs/obstacles.md); null without obstacles and keep_in."
        ),
    )
    min_clearance_s: float | None = Field(
        None, description="Arc length (m) near which min_clearance is reached; null without obstacles."
    )


class Avoidance(_Response):
    method: Literal["free", "word", "route"] = Field(
        description=(
            "free: the obstacle-free answer was clear; word: another candidate word of the two poses; route: a route "
            "around the obstacles through added via points."
        )
    )
    clearance: float = Field(description="The clearance asked for (m).")
    via_points: list[list[float]] = Field(description="The via points [x, y] (m) the planner added, in path order.")
    nearest: str | None = Field(description="The field of the obstacle nearest to the path (obstacles[i] or keep_in).")


class PlanResponse(_Response):
    word: str = Field(description="Word of the smooth path (concatenated over legs for routes).")
    length: float = Field(description="Length of the smooth path (m).")
    dubins: DubinsRef = Field(description="The discontinuous Dubins reference.")
    parameters: PlanParameters = Field(description="Shape and limits in force.")
    segments: list[Segment] = Field(description="The path's pieces in order; k(s) is exact from these alone.")
    turns: list[TurnOut] = Field(description="Turns of the path in order.")
    waypoint_s: list[float] = Field(description="Arc length at which each via point is crossed (m).")
    samples: PlanSamples | None = Field(
        None, description="The sampled path (omitted in batch answers without samples)."
    )
    guidance: Guidance | None = Field(None, description="Guidance law at constant speed.")
    checks: Checks = Field(description="Independent checks of the answer.")
    avoidance: Avoidance | None = Field(
        None, description="How the obstacles were avoided; null without obstacles and keep_in."
    )
    solve_time_ms: float = Field(description="Time spent planning (ms), sampling excluded.")
    units: Units = Field(description="Units of the numbers above.")
