"""Request and response models of the HTTP API (they are what the OpenAPI document shows).

Requests are validated strictly: unknown fields are refused, numbers must be
JSON numbers (no strings, no booleans) and finite (``NaN``, ``Infinity`` and
overflowing literals such as ``1e400`` are refused), so every 422 names the
offending field.  Responses are built as plain dicts for speed
(:mod:`service.routes.profile`); the response models here document them.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, PlainValidator, ValidationInfo, field_validator, model_validator
from pydantic_core import PydanticCustomError

__all__ = [
    "DEFAULT_SAMPLE_COUNT",
    "MAX_FAMILY_COUNT",
    "MAX_TURN_ANGLE",
    "ErrorResponse",
    "FamilyRequest",
    "HealthResponse",
    "Limits",
    "NotReadyResponse",
    "PaperForm",
    "ProfileRequest",
    "ProfileResponse",
    "ReadyResponse",
    "Sampling",
    "Shape",
]

DEFAULT_SAMPLE_COUNT = 200
MAX_FAMILY_COUNT = 1000
MAX_TURN_ANGLE = 4 * math.pi
C_MIN, C_MAX = 0.2, 10.0

ProfileKind = Literal["rise", "fall", "reversal", "turn"]
ShapeFamily = Literal["bump", "ramp"]


class _Request(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, frozen=True)


PositiveFinite = Annotated[float, Field(gt=0, allow_inf_nan=False)]
Finite = Annotated[float, Field(allow_inf_nan=False)]


def _shape_c(value: Any) -> float | str:
    if isinstance(value, str) and value == "auto":
        return value
    if not isinstance(value, bool) and isinstance(value, (int, float)):
        try:
            number = float(value)
        except OverflowError:
            number = math.inf
        if math.isfinite(number) and C_MIN <= number <= C_MAX:
            return number
    raise PydanticCustomError("shape_c", "Input should be a number in [0.2, 10] or 'auto'")


ShapeC = Annotated[
    float | str,
    PlainValidator(
        _shape_c,
        json_schema_input_type=Annotated[float, Field(ge=C_MIN, le=C_MAX)] | Literal["auto"],
    ),
]


# ----------------------------------------------------------------------------- requests


class Limits(_Request):
    """Bounds the curve must respect."""

    max_curvature: PositiveFinite = Field(description="Largest curvature allowed, kappa_max (1/m). Required, > 0.")
    max_curvature_rate: PositiveFinite | None = Field(
        None, description="Largest |d kappa / ds| allowed (1/m^2), > 0. Omit or null for no bound."
    )
    max_curvature_accel: PositiveFinite | None = Field(
        None, description="Largest |d^2 kappa / ds^2| allowed (1/m^3), > 0. Omit or null for no bound."
    )


class Shape(_Request):
    """Shape of the curvature transitions: the family and its sharpness c."""

    model_config = ConfigDict(
        json_schema_extra={"examples": [{"family": "bump", "c": "auto"}, {"family": "ramp", "c": "auto"}]}
    )

    family: ShapeFamily = Field(
        "bump",
        description=(
            "bump (default): the curvature itself follows the paper's F(s) = a*tanh(c*tan(d*s + f)) + b. "
            "ramp: the curvature *rate* follows that bump over the ramp length r at each end of a linear "
            "stretch (a clothoid whose joints are smoothed), so transitions are nearly as short as "
            "clothoids while the curvature acceleration stays bounded; without max_curvature_accel, "
            "r = 0: the clothoid itself, whose curvature acceleration is unbounded (docs/ramp.md)."
        ),
    )
    c: ShapeC = Field(
        "auto",
        description=(
            "Sharpness c of the bump (of the curvature for family bump, of its rate for family ramp), "
            "dimensionless, in [0.2, 10]; 'auto' picks the c that gives the shortest transition within "
            "the limits."
        ),
    )


class Sampling(_Request):
    """Where the path is sampled: give exactly one of `step` and `count`."""

    step: PositiveFinite | None = Field(
        None, description="Arc-length spacing of samples (m), > 0; the last sample is at the end of the path."
    )
    count: Annotated[int, Field(ge=1)] | None = Field(
        None,
        description=(
            "Number of samples, evenly spaced from s = 0 to the end of the path; at most the server's "
            "max_samples (SMOOTHPATH_MAX_SAMPLES, default 100000)."
        ),
    )

    @model_validator(mode="after")
    def _exactly_one(self) -> Sampling:
        if (self.step is None) == (self.count is None):
            raise PydanticCustomError("sampling_choice", "give exactly one of step or count")
        return self


class PaperForm(_Request):
    """Explicit parameters of F(s) = a*tanh(c*tan(d*s + f)) + b, evaluated on its interval d*s + f in (-pi/2, pi/2)."""

    a: Finite = Field(description="Half the curvature change, a (1/m).")
    b: Finite = Field(description="Mid-transition curvature, b (1/m).")
    c: PositiveFinite = Field(description="Sharpness c (dimensionless), > 0; the solver accepts [0.2, 10].")
    d: PositiveFinite = Field(description="Angular rate d (rad/m), > 0; the transition is pi/d long.")
    f: Finite = Field(description="Phase f (rad).")


class FamilyRequest(_Request):
    """Ask for the end poses of a family of turns of the same shape."""

    count: Annotated[int, Field(ge=1, le=MAX_FAMILY_COUNT)] = Field(
        description=f"Number of turns in each branch (small and large), 1..{MAX_FAMILY_COUNT}."
    )


class ProfileRequest(_Request):
    """A curvature profile to plan: from limits (tuned) or from explicit paper parameters."""

    # Field order matters: the cross-field checks below read fields validated before them.

    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {"limits": {"max_curvature": 1.0}, "kind": "rise", "sampling": {"count": 5}},
                {
                    "limits": {"max_curvature": 0.5, "max_curvature_rate": 0.5, "max_curvature_accel": 0.3},
                    "shape": {"c": "auto"},
                    "kind": "turn",
                    "turn_angle": 1.5707963267948966,
                    "sampling": {"step": 0.1},
                },
                {"paper": {"a": 0.5, "b": 0.5, "c": 1.0, "d": 3.141592653589793, "f": 1.5707963267948966}},
                {
                    "limits": {"max_curvature": 1.0, "max_curvature_rate": 1.0, "max_curvature_accel": 10.0},
                    "shape": {"family": "ramp", "c": "auto"},
                    "kind": "rise",
                    "sampling": {"count": 5},
                },
            ]
        }
    )

    paper: PaperForm | None = Field(
        None,
        description=(
            "Evaluate these explicit parameters instead of tuning from limits; then limits are optional and kind "
            "is ignored."
        ),
    )
    limits: Limits | None = Field(
        None, validate_default=True, description="Curvature bounds. Required unless paper is given."
    )
    shape: Shape = Field(
        default_factory=Shape,  # type: ignore[arg-type]  # pydantic's Field overloads; Shape() takes no argument
        description='Transition shape; default {"family": "bump", "c": "auto"}.',
    )
    kind: ProfileKind = Field(
        "rise",
        description=(
            "rise: curvature 0 -> max_curvature; fall: max_curvature -> 0; reversal: -max_curvature -> "
            "+max_curvature; turn: 0 -> peak -> 0, turning the heading by turn_angle."
        ),
    )
    turn_angle: Annotated[float, Field(ge=-MAX_TURN_ANGLE, le=MAX_TURN_ANGLE, allow_inf_nan=False)] | None = Field(
        None,
        validate_default=True,
        description=(
            "Signed heading change of a turn (rad), |turn_angle| <= 4*pi. Required when kind is 'turn', refused "
            "otherwise."
        ),
    )
    sampling: Sampling | None = Field(
        None, description=f'Sampling of the path; default {{"count": {DEFAULT_SAMPLE_COUNT}}}.'
    )
    family: FamilyRequest | None = Field(
        None, validate_default=True, description="Also return the end poses of a family of turns (needs limits)."
    )

    @field_validator("limits")
    @classmethod
    def _limits_unless_paper(cls, value: Limits | None, info: ValidationInfo) -> Limits | None:
        if value is None and "paper" in info.data and info.data["paper"] is None:
            raise PydanticCustomError("missing", "Field required (unless paper is given)")
        return value

    @field_validator("turn_angle")
    @classmethod
    def _turn_angle_with_turn(cls, value: float | None, info: ValidationInfo) -> float | None:
        if "kind" not in info.data or info.data.get("paper") is not None:
            return value  # kind itself is invalid (already reported), or ignored for a paper form
        if info.data["kind"] == "turn" and value is None:
            raise PydanticCustomError("missing", "Field required when kind is 'turn'")
        if info.data["kind"] != "turn" and value is not None:
            raise PydanticCustomError("extra_forbidden", "only allowed when kind is 'turn'")
        return value

    @field_validator("family")
    @classmethod
    def _family_needs_limits(cls, value: FamilyRequest | None, info: ValidationInfo) -> FamilyRequest | None:
        if value is not None and "limits" in info.data and info.data["limits"] is None:
            raise PydanticCustomError("missing_limits", "needs limits (the family is tuned from them)")
        return value


# ---------------------------------------------------------------------------- responses


class _Response(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Parameters(_Response):
    """Parameters of the transition F(s) = a*tanh(c*tan(d*s + f)) + b on s1 < s < s2."""

    a: float | None = Field(description="Half the curvature change, a (1/m); null for a ramp.")
    b: float | None = Field(description="Mid-transition curvature, b (1/m); null for a ramp.")
    c: float = Field(description="Sharpness c (dimensionless).")
    d: float | None = Field(description="Angular rate d (rad/m); null for a ramp.")
    f: float | None = Field(description="Phase f (rad); null for a ramp.")
    s1: float = Field(description="Start of the transition interval, where d*s1 + f = -pi/2 (m).")
    s2: float = Field(description="End of the transition interval, where d*s2 + f = pi/2 (m).")
    transition_length: float = Field(description="s2 - s1 = pi/d (m).")
    family: Literal["ramp"] | None = Field(None, description="'ramp' for a ramp (only then present).")
    ramp_length: float | None = Field(
        None, description="A ramp's ramp length r (m): 0 for the clothoid limit (only present for a ramp)."
    )


class Maxima(_Response):
    """Largest magnitudes reached along the whole path."""

    curvature: float = Field(description="max |kappa| (1/m).")
    curvature_rate: float = Field(description="max |d kappa/ds| (1/m^2).")
    curvature_accel: float | None = Field(
        description="max |d^2 kappa/ds^2| (1/m^3); null when it is unbounded (a ramp without max_curvature_accel)."
    )
    curvature_accel_bounded: bool | None = Field(
        None, description="Ramps only: false when the curvature acceleration is unbounded (the clothoid limit)."
    )


class Samples(_Response):
    """The path sampled along its arc length; all arrays have the same length."""

    s: list[float] = Field(
        description="Arc length of each sample (m): from 0, or from s1 for a paper form (its own parametrisation)."
    )
    curvature: list[float] = Field(description="Curvature kappa(s) (1/m).")
    curvature_rate: list[float] = Field(description="d kappa/ds (1/m^2).")
    curvature_accel: list[float] = Field(description="d^2 kappa/ds^2 (1/m^3).")
    x: list[float] = Field(description="Position x, starting at 0 with heading 0 along +x (m).")
    y: list[float] = Field(description="Position y (m).")
    heading: list[float] = Field(description="Heading, counter-clockwise from +x, not wrapped (rad).")


class EndPose(_Response):
    """Pose at the end of the path, starting from (0, 0) with heading 0."""

    x: float = Field(description="x (m).")
    y: float = Field(description="y (m).")
    heading: float = Field(description="Heading, not wrapped (rad).")


class Segment(_Response):
    """A piece of the path."""

    kind: Literal["line", "arc", "transition", "ramp"] = Field(
        description="line: zero curvature; arc: constant curvature; transition: F(s) (family bump); ramp: a ramp "
        "(family ramp: the curvature rate follows the bump over ramp_length at both ends)."
    )
    s0: float = Field(description="Arc length where the segment starts, in the same coordinate as samples.s (m).")
    length: float = Field(description="Length of the segment (m).")
    curvature_start: float = Field(description="Curvature at the start of the segment (1/m).")
    curvature_end: float = Field(description="Curvature at the end of the segment (1/m).")
    c: float | None = Field(
        description="Sharpness c of a transition or a ramp (dimensionless); null for lines and arcs."
    )
    ramp_length: float | None = Field(
        None,
        description=(
            "Ramps only: the ramp length r (m), 0 <= r <= length/2; 0 is the clothoid. With "
            "S = (curvature_end - curvature_start) / (length - r), the curvature rate is S beta(u/r) "
            "at distance u < r from either end (beta(x) = (tanh(c tan(pi x - pi/2)) + 1)/2) and S "
            "in between (docs/ramp.md)."
        ),
    )


class Turn(_Response):
    """How a turn was built."""

    kind: Literal["large", "small"] = Field(
        description="large: reaches max_curvature (with an arc if needed); small: the peak stays below max_curvature."
    )
    peak_curvature: float = Field(description="Largest |curvature| reached (1/m).")
    angle: float = Field(description="Heading change of the turn (rad).")


class FamilyBranch(_Response):
    """End poses of turns of one branch; all arrays have the same length."""

    x: list[float] = Field(description="End x of each turn (m).")
    y: list[float] = Field(description="End y of each turn (m).")
    heading: list[float] = Field(description="End heading of each turn (rad).")
    angle: list[float] = Field(description="Turn angle of each turn (rad).")


class Family(_Response):
    """End poses of small turns (peak below max_curvature) and large turns."""

    small: FamilyBranch = Field(description="Turns whose peak curvature stays below max_curvature.")
    large: FamilyBranch = Field(description="Turns that reach max_curvature.")


class Units(_Response):
    """Units of every number in the answer."""

    length: Literal["m"] = Field("m", description="Lengths and positions: metres.")
    angle: Literal["rad"] = Field("rad", description="Angles and headings: radians.")
    curvature: Literal["1/m"] = Field("1/m", description="Curvature: 1/m.")
    curvature_rate: Literal["1/m^2"] = Field("1/m^2", description="Curvature rate: 1/m^2.")
    curvature_accel: Literal["1/m^3"] = Field("1/m^3", description="Curvature acceleration: 1/m^3.")


class ProfileResponse(_Response):
    """A planned curvature profile; every number is finite."""

    parameters: Parameters = Field(description="Parameters of the transition.")
    maxima: Maxima = Field(description="Largest curvature, rate and acceleration along the path.")
    samples: Samples = Field(description="The sampled path.")
    end_pose: EndPose = Field(description="Pose at the end of the path.")
    segments: list[Segment] = Field(description="The path's pieces, in order.")
    turn: Turn | None = Field(description="Turn details when kind is 'turn', else null.")
    family: Family | None = Field(description="Turn family when requested, else null.")
    units: Units = Field(description="Units of the numbers above.")


class HealthResponse(_Response):
    status: Literal["ok"] = Field(description="Always 'ok' while the process serves requests (liveness).")


class ReadyResponse(_Response):
    status: Literal["ready"] = Field(description="'ready': the pose-table cache is warm.")
    hits: int = Field(description="Pose-table cache hits since start.")
    misses: int = Field(description="Pose-table cache misses since start.")
    size: int = Field(description="Pose tables held.")
    maxsize: int = Field(description="Pose tables the cache holds at most.")


class NotReadyResponse(_Response):
    status: Literal["not_ready"] = Field(description="Start-up (cache warm-up) has not finished.")


class ErrorItem(_Response):
    type: str = Field(description="Machine-readable error type, e.g. greater_than, missing, invalid_input.")
    loc: list[str | int] = Field(
        description='Location of the offending value, e.g. ["body", "limits", "max_curvature"].'
    )
    msg: str = Field(description="What is wrong with it.")
    input: Any = Field(None, description="The offending value, when it is a JSON scalar (NaN/Infinity as strings).")
    ctx: dict[str, Any] | None = Field(None, description="Details of the constraint.")


class ErrorResponse(_Response):
    """The one error shape of every failure: no stack trace or internal path is ever part of it."""

    code: str = Field(
        description=(
            "Stable machine-readable error code: invalid_input (422, the input is at fault), limit_exceeded "
            "(422 or 413: over a server limit - samples, waypoints, obstacles, batch items, family count, body "
            "size), no_path (422, no path keeps the clearance from the obstacles within the solve-time budget), "
            "unauthorized (401, API key missing or wrong), over_budget (503, the solve took longer than the "
            "server's solve-time budget), busy (503, all solver slots of the worker are taken; see "
            "Retry-After), not_ready (503, start-up not finished), solver_failure (500, a bug, logged with "
            "the request), internal_error (500), not_found (404), method_not_allowed (405), bad_request (400)."
        )
    )
    message: str = Field(
        description=(
            "Human-readable message; for invalid_input and limit_exceeded it starts with the field path, e.g. "
            "'limits.max_curvature: ...'."
        )
    )
    field: str | None = Field(
        description=(
            "Dotted path of the (first) offending field, e.g. 'limits.max_curvature' or 'body'; null when no field "
            "is at fault."
        )
    )
    detail: list[ErrorItem] | str | None = Field(
        description="Per-field errors (422: `loc` is the full location), the HTTP error text, or null."
    )
