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

from typing import Annotated, Any, Literal

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, PlainValidator, ValidationError
from pydantic_core import InitErrorDetails, PydanticCustomError

from .geoframe import MAX_HALF_WIDTH_M, MAX_LATITUDE, MAX_SCALE_ERROR
from .obstacle_schemas import MAX_OBSTACLES, _closed, _Geometry
from .plan_schemas import MAX_WAYPOINTS, PlanRequest, PlanResponse, PlanSamples, _Request, _Response
from .schemas import Units

__all__ = [
    "FRAMES",
    "GeoMapFields",
    "GeoPlanRequest",
    "GeoPlanResponse",
    "GeoPoint",
    "GeoPose",
    "LonLatMultiPolygon",
    "LonLatObstacle",
    "LonLatPolygon",
    "PlanBody",
    "validate_plan_body",
]

#: The frames of a request.
FRAMES = ("local", "wgs84")
#: Largest |course| accepted (deg).
MAX_COURSE = 360.0

Latitude = Annotated[float, Field(ge=-MAX_LATITUDE, le=MAX_LATITUDE, allow_inf_nan=False)]
Longitude = Annotated[float, Field(ge=-180.0, le=180.0, allow_inf_nan=False)]
Course = Annotated[float, Field(ge=-MAX_COURSE, le=MAX_COURSE, allow_inf_nan=False)]

_EXTENT = (
    f"every position of the mission (and its path) within {MAX_HALF_WIDTH_M:g} m of the central "
    f"meridian of the mission's projection, where its scale error stays below {MAX_SCALE_ERROR:g}; "
    "farther is a 422 naming the field"
)


class GeoPose(_Request):
    """A pose on the WGS 84 ellipsoid: latitude, longitude (deg) and course (deg, clockwise from true north)."""

    lat: Latitude = Field(description=f"Latitude (deg, WGS 84), |lat| <= {MAX_LATITUDE:g}.")
    lon: Longitude = Field(description="Longitude (deg, WGS 84), -180..180.")
    course: Course = Field(
        description="Course over ground (deg), clockwise from true north (0 north, 90 east), |course| <= 360."
    )


class GeoPoint(_Request):
    """A via point on the WGS 84 ellipsoid (deg); its course is free."""

    lat: Latitude = Field(description="Latitude (deg, WGS 84).")
    lon: Longitude = Field(description="Longitude (deg, WGS 84).")


# ------------------------------------------------------------------ the map in [lon, lat] --
def _lon_lat(position: list) -> list:
    lon, lat = position
    if not -180.0 <= lon <= 180.0:
        raise PydanticCustomError(
            "longitude_range", "longitude (the position's first number) must be in [-180, 180], got {lon}", {"lon": lon}
        )
    if not -MAX_LATITUDE <= lat <= MAX_LATITUDE:
        raise PydanticCustomError(
            "latitude_range",
            "latitude (the position's second number) must be in "
            "[-{max}, {max}] (true north is undefined at the poles), got {lat}",
            {"lat": lat, "max": MAX_LATITUDE},
        )
    return position


LonLatPosition = Annotated[
    list[Annotated[float, Field(allow_inf_nan=False)]],
    Field(
        min_length=2,
        max_length=2,
        description=(
            "[longitude, latitude] (deg, WGS 84; RFC 7946 order): longitude in [-180, 180], "
            f"|latitude| <= {MAX_LATITUDE:g}."
        ),
    ),
    AfterValidator(_lon_lat),
]
LonLatRing = Annotated[
    list[LonLatPosition],
    Field(
        min_length=4,
        description=("A closed linear ring: at least 4 [lon, lat] positions, the last equal to the first."),
    ),
    AfterValidator(_closed),
]


class LonLatPolygon(_Geometry):
    """A GeoJSON Polygon in [lon, lat] (RFC 7946 section 3.1.6): the exterior ring, then holes."""

    type: Literal["Polygon"] = Field(description="'Polygon'.")
    coordinates: Annotated[list[LonLatRing], Field(min_length=1)] = Field(
        description="Rings: the exterior first, then holes; each closed, at least 4 positions [lon, lat] (deg)."
    )


class LonLatMultiPolygon(_Geometry):
    """A GeoJSON MultiPolygon in [lon, lat] (RFC 7946 section 3.1.7)."""

    type: Literal["MultiPolygon"] = Field(description="'MultiPolygon'.")
    coordinates: Annotated[list[Annotated[list[LonLatRing], Field(min_length=1)]], Field(min_length=1)] = Field(
        description="Polygons, each a list of rings (exterior first, then holes), positions [lon, lat] (deg)."
    )


LonLatObstacle = Annotated[LonLatPolygon | LonLatMultiPolygon, Field(discriminator="type")]

_GEO_OBSTACLES_DOC = (
    "No-go zones: GeoJSON Polygons or MultiPolygons with [lon, lat] positions (deg, RFC 7946), as the local "
    "frame's `obstacles` in metres (docs/obstacles.md). Their positions count in the mission's centre and "
    f"extent ({MAX_HALF_WIDTH_M:g} m of the central meridian: farther is a 422 naming `obstacles.<i>`); their "
    "edges (straight in [lon, lat], RFC 7946) are mapped into the plane to 1 mm (docs/geographic.md)."
)
_GEO_KEEP_IN_DOC = (
    "A GeoJSON Polygon in [lon, lat] (deg) the whole path stays inside, at least `clearance` from "
    "its boundary; its positions count in the mission's centre and extent (field `keep_in`)."
)


class GeoMapFields(BaseModel):
    """The map of a wgs84 batch (its top-level ``obstacles`` and ``keep_in``), validated as [lon, lat]."""

    model_config = ConfigDict(extra="forbid", strict=True, frozen=True)

    obstacles: list[LonLatObstacle] | None = Field(None, max_length=MAX_OBSTACLES, description=_GEO_OBSTACLES_DOC)
    keep_in: LonLatPolygon | None = Field(None, description=_GEO_KEEP_IN_DOC)


class GeoPlanRequest(PlanRequest):
    """A /plan request in geographic coordinates: poses as latitude, longitude and course."""

    model_config = {
        "json_schema_extra": {
            "examples": [
                {
                    "frame": "wgs84",
                    "start": {"lat": 47.3686, "lon": 8.5392, "course": 45.0},
                    "goal": {"lat": 47.3712, "lon": 8.5468, "course": 120.0},
                    "limits": {"max_curvature": 0.05, "max_curvature_rate": 0.005},
                    "sampling": {"count": 5},
                }
            ]
        }
    }

    frame: Literal["wgs84"] = Field(  # type: ignore[assignment]  # pydantic: the wgs84 frame of this subclass
        description=(
            "`wgs84`: positions are WGS 84 latitude/longitude in degrees and headings are courses in degrees "
            "clockwise from true north. The path is planned in a transverse Mercator plane centred on the "
            "mission (the answer's `frame` states its PROJ string and scale-error bound); "
            f"{_EXTENT}."
        )
    )
    start: GeoPose = Field(  # type: ignore[assignment]  # pydantic: the field in geographic coordinates
        description="Start pose; the path starts here with zero curvature."
    )
    goal: GeoPose = Field(  # type: ignore[assignment]  # pydantic: the field in geographic coordinates
        description="Goal pose; the path ends exactly here with zero curvature."
    )
    waypoints: list[GeoPoint] = Field(  # type: ignore[assignment]  # pydantic: the field in geographic coordinates
        default_factory=list,
        max_length=MAX_WAYPOINTS,
        description="Via points crossed exactly, in order (courses free); the same caps as in the local frame.",
    )

    obstacles: list[LonLatObstacle] | None = Field(  # type: ignore[assignment]  # pydantic: the map in [lon, lat]
        None, max_length=MAX_OBSTACLES, description=_GEO_OBSTACLES_DOC
    )
    keep_in: LonLatPolygon | None = Field(  # type: ignore[assignment]  # pydantic: the map in [lon, lat]
        None, description=_GEO_KEEP_IN_DOC
    )


# --------------------------------------------------------------------------- the /plan body --
def validate_plan_body(value: Any) -> PlanRequest:
    """A /plan body: a GeoPlanRequest when ``frame`` is ``wgs84``, else a PlanRequest (validated as
    FastAPI validates a model body, so a local request and its errors are unchanged)."""
    if isinstance(value, dict) and "frame" in value:
        frame = value["frame"]
        if frame == "wgs84":
            return GeoPlanRequest.model_validate(value)
        if frame != "local":
            raise ValidationError.from_exception_data(
                "PlanRequest",
                [
                    InitErrorDetails(
                        type="literal_error", loc=("frame",), input=frame, ctx={"expected": "'local' or 'wgs84'"}
                    )
                ],
            )
    return PlanRequest.model_validate(value, from_attributes=True)


#: What service.fastpath validates plain bodies as (a function attribute, read there).
validate_plan_body.local_model = PlanRequest  # type: ignore[attr-defined]

#: The body of POST /plan: a local PlanRequest or a GeoPlanRequest (by its ``frame``).
PlanBody = Annotated[Any, PlainValidator(validate_plan_body, json_schema_input_type=PlanRequest | GeoPlanRequest)]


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
    projection: str = Field(
        description=(
            "PROJ string of the plane: transverse Mercator centred on the mission, scale 1 on its central meridian."
        )
    )
    centre: FrameCentre = Field(description="Centre of the projection (the middle of the request's positions).")
    half_width: float = Field(
        description="Farthest any point of the mission (its inputs and its path) lies from the central meridian (m)."
    )
    max_half_width: float = Field(description=f"The extent accepted: at most {MAX_HALF_WIDTH_M:g} m.")
    scale_error_bound: float = Field(
        description=(
            "Bound of |k - 1| (k: the projection's scale, plane length / ground length) over the mission: lengths "
            "and curvatures on the ground are within this relative error of the plane's."
        )
    )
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
