"""Request and response models of POST /plan/batch.

The items are declared (and shown in the OpenAPI document) as /plan requests,
but the request model accepts any JSON value per item: each item is validated
on its own in the route (``PlanRequest.model_validate``), so that one bad item
becomes a per-item error instead of failing the whole batch.  Only the shape
of the batch itself (``items`` a list of 1..MAX_BATCH_ITEMS entries,
``samples`` a boolean, no other field) fails the request with a 422.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, PlainValidator

from .geo_schemas import GeoPlanResponse, GeoUnits
from .obstacle_schemas import MAX_OBSTACLES, GeoPolygon, Obstacle
from .plan_schemas import _CLEARANCE_DOC, Clearance, PlanRequest, PlanResponse
from .schemas import ErrorItem, Units

__all__ = [
    "MAX_BATCH_ITEMS",
    "BatchColumnarResponse",
    "BatchItemError",
    "BatchPlanResult",
    "BatchRequest",
    "BatchResponse",
    "GeoBatchPlanResult",
]

#: Most items in one batch; it also bounds the work (and the answer) of one request.
MAX_BATCH_ITEMS = 10_000


def _raw_item(value: Any) -> Any:
    return value  # validated item by item in the route


#: One item: documented as a PlanRequest, accepted as-is (validated by the route).
RawPlanItem = Annotated[Any, PlainValidator(_raw_item, json_schema_input_type=PlanRequest)]


class BatchRequest(BaseModel):
    """Many /plan requests in one: answered in order, one result (or per-item error) per item."""

    model_config = ConfigDict(
        extra="forbid",
        strict=True,
        frozen=True,
        json_schema_extra={
            "examples": [
                {
                    "items": [
                        {
                            "start": {"x": 0.0, "y": 0.0, "heading": 0.0},
                            "goal": {"x": 10.0, "y": 5.0, "heading": 1.0},
                            "limits": {"max_curvature": 1.0, "max_curvature_rate": 1.0},
                        },
                        {
                            "start": {"x": 10.0, "y": 0.0, "heading": 0.5235987755982988},
                            "goal": {"x": 0.0, "y": 10.0, "heading": 1.0471975511965976},
                            "limits": {"max_curvature": 1.0},
                            "shape": {"c": 1.0},
                        },
                    ],
                    "samples": False,
                }
            ]
        },
    )

    items: Annotated[list[RawPlanItem], Field(min_length=1, max_length=MAX_BATCH_ITEMS)] = Field(
        description=(
            f"The two-pose /plan requests, 1..{MAX_BATCH_ITEMS}. Each is validated on its own: an invalid "
            "item gets a per-item error at its index and the others are still planned. `waypoints` are "
            "refused per item (plan routes with POST /plan)."
        )
    )
    format: Literal["list", "columnar"] = Field(
        "list",
        description=(
            "`list` (default): `results`, one /plan answer (or per-item error) per item, in order. "
            "`columnar`: one array per field across the planned items (`rows`), the segments, turns and "
            "samples as flat arrays with per-row `offsets` (Arrow's list layout: row r's entries are "
            "`offsets[r]:offsets[r+1]`), and `errors`, the per-item errors; see BatchColumnarResponse."
        ),
    )
    samples: bool = Field(
        False,
        description=(
            "Include each path's `samples` and `guidance` (as /plan does, per the item's `sampling`). "
            "Default false: everything else of the /plan answer. With true, the samples of the whole "
            "answer are capped at the server's max_samples in total."
        ),
    )
    frame: Literal["local", "wgs84"] = Field(
        "local",
        description=(
            "Coordinates of every item: `local` (default; items are PlanRequests) or `wgs84` (items are "
            "GeoPlanRequests, their `frame` may be left out; each is planned in the plane of its own "
            "mission and answered as POST /plan answers it). An item whose own `frame` differs gets a "
            "per-item error naming `frame`."
        ),
    )
    obstacles: list[Obstacle] | None = Field(
        None,
        max_length=MAX_OBSTACLES,
        description=(
            "No-go zones shared by every item (one map for a fleet): GeoJSON Polygons or MultiPolygons, as /plan's "
            "`obstacles`; items must not carry their own. An item whose start or goal is inside one (or nearer than "
            "`clearance`), or for which no clear path is found, gets a per-item error."
        ),
    )
    keep_in: GeoPolygon | None = Field(
        None, description="A GeoJSON Polygon every item's path stays inside, as /plan's `keep_in`."
    )
    clearance: Clearance = Field(0.0, description=_CLEARANCE_DOC)


class _Response(BaseModel):
    model_config = ConfigDict(extra="forbid")


class BatchPlanResult(PlanResponse):
    """The /plan answer for one item, with its index (without samples and guidance unless asked)."""

    index: int = Field(description="Position of the item in `items` (from 0).")


class GeoBatchPlanResult(GeoPlanResponse):
    """The /plan answer for one item of a wgs84 batch, with its index (its `frame` block and, with
    samples, the lat, lon and course columns)."""

    index: int = Field(description="Position of the item in `items` (from 0).")


class BatchItemError(_Response):
    """An item that could not be planned: the error /plan would answer for it alone, with its index."""

    index: int = Field(description="Position of the item in `items` (from 0).")
    code: str = Field(
        description=(
            "Stable error code: invalid_input (the item is at fault), solver_failure or internal_error (a bug, logged)."
        )
    )
    message: str = Field(
        description=(
            "Human-readable message; for invalid_input it starts with the field path inside the item, e.g. "
            "'limits.max_curvature: ...'."
        )
    )
    field: str | None = Field(
        description=(
            "Field path inside the item at fault (the first one), e.g. 'limits.max_curvature'; null when none can "
            "be named."
        )
    )
    detail: list[ErrorItem] | None = Field(
        None,
        description=(
            'Per-field errors of an invalid item; `loc` is the full location in the request body, e.g. ["body", '
            '"items", 3, "goal"].'
        ),
    )


class BatchResponse(_Response):
    """The results in the order of `items`; every number is finite."""

    results: list[BatchPlanResult | GeoBatchPlanResult | BatchItemError] = Field(
        description="One entry per item, in order: the plan (it has `word`) or the item's error (it has `code`)."
    )
    count: int = Field(description="Number of items (= len(results)).")
    errors: int = Field(description="Number of results that are errors.")


class BatchRows(_Response):
    """One entry per planned item (row r), in item order."""

    index: list[int] = Field(description="Item index (in `items`) of each row.")
    word: list[str] = Field(description="Word of the smooth path.")
    length: list[float] = Field(description="Length of the smooth path (m).")
    dubins_word: list[str] = Field(description="Word of the Dubins reference.")
    dubins_length: list[float] = Field(description="Length of the Dubins reference (m).")
    c: list[float] = Field(description="Shape number c in force (also the c of every transition of the row).")
    transition_length: list[float] = Field(description="Full-amplitude transition length (m).")
    max_curvature: list[float] = Field(description="Curvature limit in force (1/m).")
    max_curvature_rate: list[float] = Field(description="Rate limit in force (1/m^2).")
    max_curvature_accel: list[float | None] = Field(
        description=(
            "Acceleration limit in force (1/m^3); null where it is unbounded (a ramp row without max_curvature_accel)."
        )
    )
    end_position_error: list[float] = Field(description="Re-integrated end position error (m).")
    end_heading_error: list[float] = Field(description="Re-integrated end heading error (rad).")
    max_abs_curvature: list[float] = Field(description="True max |kappa| (1/m).")
    max_abs_curvature_rate: list[float] = Field(description="True max |dkappa/ds| (1/m^2).")
    max_abs_curvature_accel: list[float | None] = Field(
        description="True max |d^2kappa/ds^2| (1/m^3); null where it is unbounded (see curvature_accel_bounded)."
    )
    within_limits: list[bool] = Field(description="All maxima within the limits in force.")
    min_clearance: list[float | None] = Field(
        description="Certified least distance (m) from the path to the obstacles and the keep-in boundary; "
        "null without obstacles (see POST /plan's checks.min_clearance)."
    )
    min_clearance_s: list[float | None] = Field(
        description="Arc length (m) where that least distance is; null without obstacles."
    )
    avoidance: list[dict[str, Any] | None] | None = Field(
        None, description="A batch among obstacles: each row's `avoidance` block, as POST /plan answers it."
    )
    solve_time_ms: list[float] = Field(description="Planning time per item (ms): its share of its group's.")
    family: list[Literal["bump", "ramp"]] | None = Field(
        None, description="Transition family per row; present only when a row is of family ramp."
    )
    frame: list[dict[str, Any]] | None = Field(
        None,
        description="A wgs84 batch: each row's frame block, as POST /plan answers it (projection, centre, "
        "scale-error bound, the poses in the plane).",
    )
    ramp_length: list[float | None] | None = Field(
        None, description="Ramp rows: the ramp length r of the full-amplitude transition (m); null for bump rows."
    )
    curvature_accel_bounded: list[bool | None] | None = Field(
        None, description="Ramp rows: false where the curvature acceleration is unbounded; null for bump rows."
    )


class BatchSegments(_Response):
    """All segments of all rows; row r's are `offsets[r]:offsets[r+1]`."""

    offsets: list[int] = Field(description="rows + 1 offsets into the arrays below.")
    kind: list[Literal["line", "arc", "transition", "ramp"]] = Field(description="Segment kind.")
    s0: list[float] = Field(description="Arc length where the segment starts (m).")
    length: list[float] = Field(description="Segment length (m).")
    curvature_start: list[float] = Field(description="Curvature at its start (1/m).")
    curvature_end: list[float] = Field(description="Curvature at its end (1/m).")
    ramp_length: list[float | None] | None = Field(
        None,
        description="A ramp segment's ramp length r (m; null for other segments); present only when a row is a ramp.",
    )


class BatchTurns(_Response):
    """All turns of all rows; row r's are `offsets[r]:offsets[r+1]`."""

    offsets: list[int] = Field(description="rows + 1 offsets.")
    direction: list[Literal["L", "R"]] = Field(description="Turn direction.")
    angle: list[float] = Field(description="Signed heading change (rad).")
    kind: list[Literal["large", "small"]] = Field(description="large: reaches max_curvature.")
    peak_curvature: list[float] = Field(description="Peak |curvature| (1/m).")


class BatchSamples(_Response):
    """All samples of all rows (with `samples: true`); row r's are `offsets[r]:offsets[r+1]`."""

    offsets: list[int] = Field(description="rows + 1 offsets.")
    s: list[float] = Field(description="Arc length (m).")
    x: list[float] = Field(description="x (m).")
    y: list[float] = Field(description="y (m).")
    heading: list[float] = Field(description="Heading (rad), continuous.")
    curvature: list[float] = Field(description="Curvature (1/m).")
    curvature_rate: list[float] = Field(description="d curvature / ds (1/m^2).")
    curvature_accel: list[float] = Field(description="d^2 curvature / ds^2 (1/m^3).")
    lat: list[float] | None = Field(None, description="A wgs84 batch: latitude of each sample (degrees).")
    lon: list[float] | None = Field(None, description="A wgs84 batch: longitude of each sample (degrees).")
    course: list[float] | None = Field(
        None, description="A wgs84 batch: course over ground (degrees clockwise from true north)."
    )


class BatchGuidance(_Response):
    """The guidance law (with `samples: true`): per row `speed`, `duration` and the cost terms; per
    sample (the samples' offsets) `t`, `turn_rate`, `lateral_accel`, `lateral_jerk`."""

    speed: list[float] = Field(description="Constant speed per row (m/s).")
    duration: list[float] = Field(description="length / speed per row (s).")
    t: list[float] = Field(description="Time of each sample (s).")
    turn_rate: list[float] = Field(description="v * kappa (rad/s).")
    lateral_accel: list[float] = Field(description="v^2 * kappa (m/s^2).")
    lateral_jerk: list[float] = Field(description="v^3 * dkappa/ds (m/s^3).")
    lateral_accel_squared: list[float] = Field(description="Cost term per row (m^2/s^3).")
    lateral_jerk_squared: list[float] = Field(description="Cost term per row (m^2/s^5).")
    turn_rate_squared: list[float] = Field(description="Cost term per row (rad^2/s).")


class BatchColumnarResponse(_Response):
    """The answer with `format: "columnar"`: arrays across the planned items; every number is finite."""

    model_config = ConfigDict(
        extra="forbid",
        json_schema_extra={
            "examples": [
                {
                    "format": "columnar",
                    "count": 2,
                    "planned": 1,
                    "rows": {
                        "index": [0],
                        "word": ["LSL"],
                        "length": [14.2],
                        "dubins_word": ["LSL"],
                        "dubins_length": [13.9],
                        "c": [1.0],
                        "transition_length": [1.5707963267948966],
                        "max_curvature": [1.0],
                        "max_curvature_rate": [1.0],
                        "max_curvature_accel": [2.0],
                        "end_position_error": [1e-15],
                        "end_heading_error": [0.0],
                        "max_abs_curvature": [1.0],
                        "max_abs_curvature_rate": [1.0],
                        "max_abs_curvature_accel": [1.9],
                        "within_limits": [True],
                        "solve_time_ms": [0.02],
                    },
                    "segments": {
                        "offsets": [0, 3],
                        "kind": ["transition", "line", "transition"],
                        "s0": [0.0, 1.2, 12.8],
                        "length": [1.2, 11.6, 1.4],
                        "curvature_start": [0.0, 0.0, 0.0],
                        "curvature_end": [0.0, 0.0, 0.0],
                    },
                    "turns": {
                        "offsets": [0, 2],
                        "direction": ["L", "L"],
                        "angle": [0.3, 0.7],
                        "kind": ["small", "small"],
                        "peak_curvature": [0.5, 0.8],
                    },
                    "errors": [
                        {
                            "index": 1,
                            "code": "invalid_input",
                            "message": "limits.max_curvature: Input should be greater than 0",
                            "field": "limits.max_curvature",
                            "detail": None,
                        }
                    ],
                    "units": {
                        "length": "m",
                        "angle": "rad",
                        "curvature": "1/m",
                        "curvature_rate": "1/m^2",
                        "curvature_accel": "1/m^3",
                    },
                }
            ]
        },
    )

    format: Literal["columnar"] = Field(description="Always 'columnar'.")
    count: int = Field(description="Number of items.")
    planned: int = Field(description="Number of rows (planned items); count - planned items are in `errors`.")
    rows: BatchRows = Field(description="Per planned item.")
    segments: BatchSegments = Field(description="Segments, flat with per-row offsets.")
    turns: BatchTurns = Field(description="Turns, flat with per-row offsets.")
    samples: BatchSamples | None = Field(None, description="Samples, flat with per-row offsets (samples: true).")
    guidance: BatchGuidance | None = Field(None, description="Guidance (samples: true).")
    errors: list[BatchItemError] = Field(description="The per-item errors, in item order.")
    units: Units | GeoUnits = Field(
        description="Units of the numbers above (a wgs84 batch adds lat, lon and course: degrees)."
    )
