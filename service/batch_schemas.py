"""Request and response models of POST /plan/batch.

The items are declared (and shown in the OpenAPI document) as /plan requests,
but the request model accepts any JSON value per item: each item is validated
on its own in the route (``PlanRequest.model_validate``), so that one bad item
becomes a per-item error instead of failing the whole batch.  Only the shape
of the batch itself (``items`` a list of 1..MAX_BATCH_ITEMS entries,
``samples`` a boolean, no other field) fails the request with a 422.
"""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field, PlainValidator

from .obstacle_schemas import MAX_OBSTACLES, GeoPolygon, Obstacle
from .plan_schemas import _CLEARANCE_DOC, Clearance, PlanRequest, PlanResponse
from .schemas import ErrorItem

__all__ = ["MAX_BATCH_ITEMS", "BatchItemError", "BatchPlanResult", "BatchRequest", "BatchResponse"]

#: Most items in one batch; it also bounds the work (and the answer) of one request.
MAX_BATCH_ITEMS = 10_000


def _raw_item(value: Any) -> Any:
    return value  # validated item by item in the route


#: One item: documented as a PlanRequest, accepted as-is (validated by the route).
RawPlanItem = Annotated[Any, PlainValidator(_raw_item, json_schema_input_type=PlanRequest)]


class BatchRequest(BaseModel):
    """Many /plan requests in one: answered in order, one result (or per-item error) per item."""

    model_config = ConfigDict(extra="forbid", strict=True, frozen=True, json_schema_extra={"examples": [{
        "items": [
            {"start": {"x": 0.0, "y": 0.0, "heading": 0.0}, "goal": {"x": 10.0, "y": 5.0, "heading": 1.0},
             "limits": {"max_curvature": 1.0, "max_curvature_rate": 1.0}},
            {"start": {"x": 10.0, "y": 0.0, "heading": 0.5235987755982988},
             "goal": {"x": 0.0, "y": 10.0, "heading": 1.0471975511965976},
             "limits": {"max_curvature": 1.0}, "shape": {"c": 1.0}},
        ],
        "samples": False}]})

    items: Annotated[list[RawPlanItem], Field(min_length=1, max_length=MAX_BATCH_ITEMS)] = Field(
        description=(
            f"The two-pose /plan requests, 1..{MAX_BATCH_ITEMS}. Each is validated on its own: an invalid "
            "item gets a per-item error at its index and the others are still planned. `waypoints` are "
            "refused per item (plan routes with POST /plan)."))
    samples: bool = Field(
        False, description=(
            "Include each path's `samples` and `guidance` (as /plan does, per the item's `sampling`). "
            "Default false: everything else of the /plan answer. With true, the samples of the whole "
            "answer are capped at the server's max_samples in total."))
    obstacles: list[Obstacle] | None = Field(None, max_length=MAX_OBSTACLES, description=(
        "No-go zones shared by every item (one map for a fleet): GeoJSON Polygons or MultiPolygons, as /plan's "
        "`obstacles`; items must not carry their own. An item whose start or goal is inside one (or nearer than "
        "`clearance`), or for which no clear path is found, gets a per-item error."))
    keep_in: GeoPolygon | None = Field(None, description="A GeoJSON Polygon every item's path stays inside, as /plan's `keep_in`.")
    clearance: Clearance = Field(0.0, description=_CLEARANCE_DOC)


class _Response(BaseModel):
    model_config = ConfigDict(extra="forbid")


class BatchPlanResult(PlanResponse):
    """The /plan answer for one item, with its index (without samples and guidance unless asked)."""

    index: int = Field(description="Position of the item in `items` (from 0).")


class BatchItemError(_Response):
    """An item that could not be planned: the error /plan would answer for it alone, with its index."""

    index: int = Field(description="Position of the item in `items` (from 0).")
    code: str = Field(description="Stable error code: invalid_input (the item is at fault), solver_failure or internal_error (a bug, logged).")
    message: str = Field(description="Human-readable message; for invalid_input it starts with the field path inside the item, e.g. 'limits.max_curvature: ...'.")
    field: str | None = Field(description="Field path inside the item at fault (the first one), e.g. 'limits.max_curvature'; null when none can be named.")
    detail: list[ErrorItem] | None = Field(
        None, description="Per-field errors of an invalid item; `loc` is the full location in the request body, e.g. [\"body\", \"items\", 3, \"goal\"].")


class BatchResponse(_Response):
    """The results in the order of `items`; every number is finite."""

    results: list[BatchPlanResult | BatchItemError] = Field(
        description="One entry per item, in order: the plan (it has `word`) or the item's error (it has `code`).")
    count: int = Field(description="Number of items (= len(results)).")
    errors: int = Field(description="Number of results that are errors.")
