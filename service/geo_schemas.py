"""Request and response models of the geographic frame (``"frame": "wgs84"``) of POST /plan.

A wgs84 request is a /plan request whose poses are ``{lat, lon, course}`` (degrees;
course clockwise from true north) and whose via points are ``{lat, lon}``; everything
else (limits, shape, speed, comfort, sampling, words) is the same as in the local frame
(:class:`GeoPlanRequest` is a :class:`~service.plan_schemas.PlanRequest` with those three
fields retyped).  :data:`PlanBody` is the body of POST /plan: a ``frame`` of ``wgs84``
is validated as a GeoPlanRequest, anything else exactly as a PlanRequest (so local
requests, and their error answers, are what they were).
"""

from __future__ import annotations

from typing import Annotated, Any, Literal, Union

from pydantic import Field, PlainValidator, ValidationError, field_validator
from pydantic_core import InitErrorDetails

from .geoframe import MAX_HALF_WIDTH_M, MAX_LATITUDE, MAX_SCALE_ERROR
from .plan_schemas import MAX_WAYPOINTS, PlanRequest, PlanResponse, PlanSamples, _Request, _Response
from .schemas import Units

__all__ = ["FRAMES", "GeoPlanRequest", "GeoPlanResponse", "GeoPoint", "GeoPose", "PlanBody", "validate_plan_body"]

#: The frames of a request.
FRAMES = ("local", "wgs84")
#: Largest |course| accepted (deg).
MAX_COURSE = 360.0

Latitude = Annotated[float, Field(ge=-MAX_LATITUDE, le=MAX_LATITUDE, allow_inf_nan=False)]
Longitude = Annotated[float, Field(ge=-180.0, le=180.0, allow_inf_nan=False)]
Course = Annotated[float, Field(ge=-MAX_COURSE, le=MAX_COURSE, allow_inf_nan=False)]

_EXTENT = (f"every position of the mission (and its path) within {MAX_HALF_WIDTH_M:g} m of the central "
           f"meridian of the mission's projection, where its scale error stays below {MAX_SCALE_ERROR:g}; "
           "farther is a 422 naming the field")


class GeoPose(_Request):
    """A pose on the WGS 84 ellipsoid: latitude, longitude (deg) and course (deg, clockwise from true north)."""

    lat: Latitude = Field(description=f"Latitude (deg, WGS 84), |lat| <= {MAX_LATITUDE:g}.")
    lon: Longitude = Field(description="Longitude (deg, WGS 84), -180..180.")
    course: Course = Field(description="Course over ground (deg), clockwise from true north (0 north, 90 east), |course| <= 360.")


class GeoPoint(_Request):
    """A via point on the WGS 84 ellipsoid (deg); its course is free."""

    lat: Latitude = Field(description="Latitude (deg, WGS 84).")
    lon: Longitude = Field(description="Longitude (deg, WGS 84).")


class GeoPlanRequest(PlanRequest):
    """A /plan request in geographic coordinates: poses as latitude, longitude and course."""

    model_config = {"json_schema_extra": {"examples": [{
        "frame": "wgs84",
        "start": {"lat": 47.3686, "lon": 8.5392, "course": 45.0},
        "goal": {"lat": 47.3712, "lon": 8.5468, "course": 120.0},
        "limits": {"max_curvature": 0.05, "max_curvature_rate": 0.005},
        "sampling": {"count": 5}}]}}

    frame: Literal["wgs84"] = Field(description=(
        "`wgs84`: positions are WGS 84 latitude/longitude in degrees and headings are courses in degrees "
        "clockwise from true north. The path is planned in a transverse Mercator plane centred on the "
        "mission (the answer's `frame` states its PROJ string and scale-error bound); "
        f"{_EXTENT}."))
    start: GeoPose = Field(description="Start pose; the path starts here with zero curvature.")
    goal: GeoPose = Field(description="Goal pose; the path ends exactly here with zero curvature.")
    waypoints: list[GeoPoint] = Field(
        default_factory=list, max_length=MAX_WAYPOINTS,
        description="Via points crossed exactly, in order (courses free); the same caps as in the local frame.")

    @field_validator("obstacles", "keep_in")
    @classmethod
    def _no_map_yet(cls, value: Any) -> Any:
        # a map in [lon, lat] would be read as metres by the local planner: refused, never ignored
        if value:
            raise ValueError("obstacles and keep_in are not taken in the wgs84 frame yet: plan this mission "
                             "in the local frame (metres) to avoid them")
        return value


# --------------------------------------------------------------------------- the /plan body --
def validate_plan_body(value: Any) -> PlanRequest:
    """A /plan body: a GeoPlanRequest when ``frame`` is ``wgs84``, else a PlanRequest (validated as
    FastAPI validates a model body, so a local request and its errors are unchanged)."""
    if isinstance(value, dict) and "frame" in value:
        frame = value["frame"]
        if frame == "wgs84":
            return GeoPlanRequest.model_validate(value)
        if frame != "local":
            raise ValidationError.from_exception_data("PlanRequest", [InitErrorDetails(
                type="literal_error", loc=("frame",), input=frame, ctx={"expected": "'local' or 'wgs84'"})])
    return PlanRequest.model_validate(value, from_attributes=True)


validate_plan_body.local_model = PlanRequest  # what service.fastpath validates plain bodies as

#: The body of POST /plan: a local PlanRequest or a GeoPlanRequest (by its ``frame``).
PlanBody = Annotated[Any, PlainValidator(validate_plan_body, json_schema_input_type=Union[PlanRequest, GeoPlanRequest])]


# ------------------------------------------------------------------------------ responses --
class GeoPlanSamples(PlanSamples):
    lat: list[float] = Field(description="Latitude of each sample (deg, WGS 84).")
    lon: list[float] = Field(description="Longitude of each sample (deg, WGS 84, -180..180).")
    course: list[float] = Field(description="Course at each sample (deg, clockwise from true north, 0..360).")


class FrameCentre(_Response):
    lat: float = Field(description="Latitude of origin of the projection (deg).")
    lon: float = Field(description="Central meridian of the projection (deg).")


class PlanePose(_Response):
    x: float = Field(description="x (m, east in the plane).")
    y: float = Field(description="y (m, north in the plane).")
    heading: float = Field(description="Heading (rad, counter-clockwise from +x).")


class PlanePoint(_Response):
    x: float = Field(description="x (m).")
    y: float = Field(description="y (m).")


class GeoFrameOut(_Response):
    """The plane the geographic request was planned in."""

    name: Literal["wgs84"] = Field(description="The request's frame.")
    projection: str = Field(description="PROJ string of the plane: transverse Mercator centred on the mission, scale 1 on its central meridian.")
    centre: FrameCentre = Field(description="Centre of the projection (the middle of the request's positions).")
    half_width: float = Field(description="Farthest any point of the mission (its inputs and its path) lies from the central meridian (m).")
    max_half_width: float = Field(description=f"The extent accepted: at most {MAX_HALF_WIDTH_M:g} m.")
    scale_error_bound: float = Field(description="Bound of |k - 1| (k: the projection's scale, plane length / ground length) over the mission: lengths and curvatures on the ground are within this relative error of the plane's.")
    max_scale_error: float = Field(description=f"Largest scale error accepted ({MAX_SCALE_ERROR:g}).")
    start: PlanePose = Field(description="The start pose in the plane.")
    goal: PlanePose = Field(description="The goal pose in the plane.")
    waypoints: list[PlanePoint] = Field(description="The via points in the plane.")


class GeoUnits(Units):
    lat: Literal["deg"] = Field("deg", description="Latitude: degrees.")
    lon: Literal["deg"] = Field("deg", description="Longitude: degrees.")
    course: Literal["deg"] = Field("deg", description="Course: degrees clockwise from true north.")


class GeoPlanResponse(PlanResponse):
    """The /plan answer to a wgs84 request: the plane's answer (x, y, headings in the plane of
    `frame`), with latitude, longitude and course columns in the samples and the frame it was planned in."""

    samples: GeoPlanSamples | None = Field(None, description="The sampled path, with lat, lon and course columns.")
    frame: GeoFrameOut = Field(description="The plane the request was planned in.")
    units: GeoUnits = Field(description="Units of the numbers above.")
