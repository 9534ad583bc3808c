"""POST /profile: tune a transition from curvature limits (or take explicit paper
parameters), build the path, sample it, and answer with strict JSON.

The answer is built as a plain dict of numpy arrays and returned through
:class:`~service.responses.StrictJSONResponse` (orjson, numpy-native, refuses
NaN/Infinity); ``response_model`` only documents it, FastAPI does not
re-validate a returned ``Response``.
"""

from __future__ import annotations

from typing import Any, SupportsFloat

import numpy as np
from fastapi import APIRouter, Request

from smoothpath.core.errors import InvalidInput

from ..errors import LimitExceeded, ServiceNotReady, remember_request, step_too_fine
from ..limits import Budget, documented_errors
from ..responses import StrictJSONResponse
from ..schemas import DEFAULT_SAMPLE_COUNT, ProfileRequest, ProfileResponse
from ..settings import Settings

router = APIRouter(tags=["profile"])

UNITS = {"length": "m", "angle": "rad", "curvature": "1/m", "curvature_rate": "1/m^2", "curvature_accel": "1/m^3"}
_SAMPLED = ("curvature", "curvature_rate", "curvature_accel", "x", "y", "heading")
_PARAMETERS = ("a", "b", "c", "d", "f", "s1", "s2", "transition_length")
_MAXIMA = ("curvature", "curvature_rate", "curvature_accel")
_FAMILY = ("x", "y", "heading", "angle")

_ERRORS: dict[int | str, dict[str, Any]] = documented_errors(
    invalid=(
        "`invalid_input`: the input is malformed or cannot be planned with (a query parameter: the route "
        "takes none); `limit_exceeded`: more samples "
        "than max_samples (SMOOTHPATH_MAX_SAMPLES, default 100000) or `family.count` over 1000. `message` "
        "and `field` name the field, e.g. `limits.max_curvature: ...`."
    ),
)


def _number(value: SupportsFloat | None) -> float | None:
    return None if value is None else float(value)


@router.post(
    "/profile",
    response_model=ProfileResponse,
    summary="Plan a smooth curvature profile",
    description=(
        "Tunes the transition of `shape.family` to the curvature limits - the bump F(s) = "
        "a*tanh(c*tan(d*s + f)) + b, or the ramp, whose curvature rate follows that bump - (or evaluates "
        "given `paper` parameters of the bump), builds the path for the requested kind and returns its "
        "parameters, maxima, samples, end pose and segments. Every number in the answer is finite (an "
        "unbounded curvature acceleration, a ramp without max_curvature_accel, is null with "
        "maxima.curvature_accel_bounded false); lengths are in m, angles in rad. "
        "Limits: at most max_samples samples (default 100000), a family of at most 1000 turns per branch, "
        "the body at most max_body_bytes (default 4 MiB), the solve within the solve-time budget (default 10 s)."
    ),
    responses=_ERRORS,
)
def profile(body: ProfileRequest, request: Request) -> StrictJSONResponse:
    # A plain ``def``: FastAPI runs it in its thread pool, so solver work never blocks the event loop.
    remember_request(request, body)
    state = request.app.state
    settings: Settings = state.settings
    budget = Budget(settings.solve_budget_s, route="/profile")
    step = body.sampling.step if body.sampling is not None else None
    count = body.sampling.count if body.sampling is not None else DEFAULT_SAMPLE_COUNT
    if count is not None and count > settings.max_samples:
        raise LimitExceeded("sampling.count", f"must be at most {settings.max_samples} (the server's max_samples)")

    cache = getattr(state, "cache", None)
    if not getattr(state, "ready", False) or cache is None:
        raise ServiceNotReady()

    # The solver is imported here, not at module level, so that the API
    # contract (and the OpenAPI document) can be built without it.
    from smoothpath.core import profiles
    from smoothpath.core.geometry import path as core_path
    from smoothpath.core.shapes import tuning

    tuned = table = None
    if body.limits is not None and (body.paper is None or body.family is not None):
        limits = body.limits
        tuned = tuning.tune(
            tuning.Limits(limits.max_curvature, limits.max_curvature_rate, limits.max_curvature_accel),
            body.shape.c,
            body.shape.family,
        )
        table = cache.get(tuned)

    if body.paper is not None:
        if body.shape.family != "bump":
            raise InvalidInput("shape.family", "paper parameters are the bump's F(s); use family bump with paper")
        paper = body.paper
        result = profiles.paper_profile(paper.a, paper.b, paper.c, paper.d, paper.f)
        offset = float(result.parameters["s1"])
    else:
        assert tuned is not None and table is not None, "ProfileRequest requires limits without paper"
        # make_profile takes a RampTuning too (core.profiles annotates Tuning only)
        result = profiles.make_profile(tuned, table, body.kind, body.turn_angle)
        offset = 0.0

    budget.check("building this profile")  # before any sample is built
    path = result.path
    length = float(path.length)
    if step is not None and length > step * (settings.max_samples - 1):
        raise step_too_fine(length, length / max(settings.max_samples - 1, 1), settings.max_samples)
    if step is None and count == 1:
        positions = np.zeros(1)  # one sample: the start of the path
    else:
        positions = np.asarray(
            core_path.sample_positions(length, step, None if step is not None else count), dtype=float
        )
    if positions.size > settings.max_samples:
        raise LimitExceeded(
            "sampling.step", f"gives more than {settings.max_samples} samples (the server's max_samples)"
        )
    sampled = path.sample(positions)

    samples: dict[str, Any] = {"s": positions + offset if offset else positions}
    for key in _SAMPLED:
        values = np.asarray(sampled[key], dtype=float)
        if values.shape != positions.shape:
            raise RuntimeError(f"path.sample returned {key} of shape {values.shape} for {positions.shape} positions")
        samples[key] = values

    family = None
    if body.family is not None:
        assert tuned is not None and table is not None, "ProfileRequest requires limits with family"
        poses = profiles.turn_family(tuned, table, body.family.count)
        family = {
            branch: {key: np.asarray(poses[branch][key], dtype=float) for key in _FAMILY}
            for branch in ("small", "large")
        }

    turn = result.turn
    end_x, end_y, end_heading = result.end_pose
    parameters: dict[str, float | str | None] = {key: _number(result.parameters[key]) for key in _PARAMETERS}
    maxima: dict[str, float | bool | None] = {key: float(result.maxima[key]) for key in _MAXIMA}
    ramp = result.parameters.get("family") == "ramp"
    if ramp:  # the ramp's r; an unbounded acceleration is null, and said so
        parameters.update(family="ramp", ramp_length=float(result.parameters["ramp_length"]))
        bounded = bool(np.isfinite(float(result.maxima["curvature_accel"])))
        maxima["curvature_accel_bounded"] = bounded
        if not bounded:
            maxima["curvature_accel"] = None
    content = {
        "parameters": parameters,
        "maxima": maxima,
        "samples": samples,
        "end_pose": {"x": float(end_x), "y": float(end_y), "heading": float(end_heading)},
        "segments": [
            {
                "kind": str(segment.kind),
                "s0": float(segment.s0) + offset,
                "length": float(segment.length),
                "curvature_start": float(segment.curvature_start),
                "curvature_end": float(segment.curvature_end),
                "c": None if segment.c is None else float(segment.c),
                # a ramp segment always has its ramp_length (core.geometry.path.Segment)
                **(
                    {"ramp_length": float(segment.ramp_length)}
                    if segment.kind == "ramp" and segment.ramp_length is not None
                    else {}
                ),
            }
            for segment in path.segments
        ],
        "turn": None
        if turn is None
        else {
            "kind": str(turn["kind"]),
            "peak_curvature": float(turn["peak_curvature"]),
            "angle": float(turn["angle"]),
        },
        "family": family,
        "units": UNITS,
    }
    return StrictJSONResponse(content)
