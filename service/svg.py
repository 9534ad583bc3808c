"""``format=svg`` on POST /plan: the planner page's path drawing as a standalone SVG image.

The drawing is the page's plane view (service/web/plot.js, planner.js) drawn on
the server, for reports and tickets: equal axis scales, a metre grid with
labels, the smooth path, the discontinuous Dubins reference dashed beside it,
the start and goal poses as arrows, the via points, and a caption with the key
numbers.  /plan returns only the Dubins word and length, so the reference is
rebuilt here from :mod:`core.dubins` (the answer's word for two poses; for
routes the legs through the via points at the answer's ``waypoint_headings``).

:func:`wants_svg` decides from ``?format=`` (which wins) or the ``Accept``
header (``image/svg+xml`` ranked above ``application/json``).  Errors keep the
service's JSON error shape whatever the format asked.
"""

from __future__ import annotations

import functools
import html
import math
from collections.abc import Iterable, Mapping, Sequence
from types import MappingProxyType
from typing import Any, Literal

from starlette.responses import Response

from .responses import check_finite

__all__ = [
    "Format",
    "SVG_MEDIA_TYPE",
    "OPENAPI_RESPONSES",
    "FORMAT_DESCRIPTION",
    "wants_svg",
    "render_plan_svg",
    "svg_response",
]


def escape(text: str) -> str:
    """``&``, ``<`` and ``>`` as XML character entities (xml.sax.saxutils.escape's output; the html
    module, imported in 3 ms against xml.sax's 28, does it)."""
    return html.escape(text, quote=False)


SVG_MEDIA_TYPE = "image/svg+xml"
#: Values of /plan's ``format`` query parameter (``geojson``: service/geojson.py).
Format = Literal["json", "svg", "geojson"]
WIDTH, HEIGHT = 900, 640
MARGIN = {"left": 52, "right": 16, "top": 70, "bottom": 34}
ARROW_PX = 46.0
FIT_PAD = 0.1
ARC_STEP = math.pi / 90  # rad between samples of a Dubins arc

FORMAT_DESCRIPTION = (
    "`svg` answers the path drawing as an image/svg+xml document (the planner page's plane view: "
    "grid in metres, smooth path, dashed Dubins reference, start/goal arrows, via points); `geojson` an "
    "application/geo+json FeatureCollection (the path as a LineString of its samples, start, goal and via "
    "points as Points; [lon, lat] in the wgs84 frame, planar [x, y] in metres in the local frame); `json` "
    "(default) the JSON answer. Without it, `Accept: image/svg+xml` or `Accept: application/geo+json` "
    "(ranked above application/json) also asks for the SVG or the GeoJSON. Errors are JSON either way."
)

#: Merged into /plan's documented responses: the 200 can also be an SVG image.
OPENAPI_RESPONSES: dict[int | str, dict[str, Any]] = {
    200: {
        "content": {
            SVG_MEDIA_TYPE: {"schema": {"type": "string"}},
            "application/geo+json": {
                "schema": {
                    "type": "object",
                    "description": (
                        "An RFC 7946 FeatureCollection: features path (LineString or, across the "
                        "antimeridian, MultiLineString; a Point for a path of no length), start, goal, "
                        "via-1.. (Points); a `frame` member says what the coordinates are."
                    ),
                }
            },
        },
        "description": "The plan (JSON), its drawing (SVG) with `format=svg`, or GeoJSON with `format=geojson`.",
    },
}

_STYLE = """
text { font-family: 'DejaVu Sans', Arial, sans-serif; }
.bg { fill: #ffffff; }
.plot-area { fill: #fcfdfe; stroke: #b8bec7; }
.gridline { stroke: #e6e9ee; }
.axis { stroke: #b8bec7; }
.tick { font-size: 11px; fill: #5f6670; }
.axis-title { font-size: 11px; fill: #5f6670; font-style: italic; }
.title { font-size: 15px; font-weight: bold; fill: #1d2330; }
.caption { font-size: 12px; fill: #5f6670; }
.smooth { fill: none; stroke: #1f5fbf; stroke-width: 2.5; stroke-linejoin: round; }
.dubins { fill: none; stroke: #6b6f76; stroke-width: 1.5; stroke-dasharray: 7 5; }
.start .shaft { stroke: #1a8f3a; stroke-width: 3; } .start .head, .start .body { fill: #1a8f3a; }
.goal .shaft { stroke: #c0392b; stroke-width: 3; } .goal .head, .goal .body { fill: #c0392b; }
.body { stroke: #ffffff; stroke-width: 2; }
.start .pose-label { fill: #1a8f3a; } .goal .pose-label { fill: #c0392b; }
.pose-label { font-size: 12px; font-weight: bold; }
.via { fill: #7b3fa0; stroke: #ffffff; stroke-width: 2; }
.via-label { font-size: 11px; fill: #7b3fa0; }
.legend { font-size: 11px; fill: #5f6670; }
.obstacle { fill: #c9ced6; stroke: #8a929e; stroke-width: 1; fill-rule: evenodd; }
.keep-in { fill: none; stroke: #2c8a7a; stroke-width: 2; stroke-dasharray: 10 4; fill-rule: evenodd; }
.clearance-mark { fill: none; stroke: #d35400; stroke-width: 2; }
"""


# ------------------------------------------------------------------ negotiation --
#: Accept headers up to this long are parsed once (a client sends the same header with every
#: request, and /plan reads it up to three times: GeoJSON, SVG, base64 columns), in a cache of
#: _ACCEPT_CACHE of them: at most 256 short strings, whatever the clients send.
_CACHED_ACCEPT = 512
_ACCEPT_CACHE = 256


def _accept_q(accept: str) -> Mapping[str, float]:
    """Media type -> q of an Accept header (malformed q counts as 0), read-only."""
    return _cached_q(accept) if len(accept) <= _CACHED_ACCEPT else _parse_q(accept)


def _parse_q(accept: str) -> Mapping[str, float]:
    out: dict[str, float] = {}
    for part in accept.split(","):
        fields = [f.strip() for f in part.split(";")]
        media = fields[0].lower()
        if not media:
            continue
        q = 1.0
        for param in fields[1:]:
            key, _, value = param.partition("=")
            if key.strip().lower() == "q":
                try:
                    q = float(value)
                except ValueError:
                    q = 0.0
                q = q if math.isfinite(q) else 0.0
        out[media] = max(out.get(media, 0.0), q)
    return MappingProxyType(out)


_cached_q = functools.lru_cache(maxsize=_ACCEPT_CACHE)(_parse_q)


def wants_svg(fmt: str | None, accept: str | None) -> bool:
    """True for ``format=svg``; without ``format``, when Accept ranks image/svg+xml above JSON.

    ``*/*`` (what clients send by default) and ties keep JSON, the default answer.
    """
    if fmt is not None:
        return fmt == "svg"
    if not accept:
        return False
    q = _accept_q(accept)
    svg = q.get(SVG_MEDIA_TYPE, q.get("image/*", 0.0))
    json_q = q.get("application/json", q.get("application/*", q.get("*/*", 0.0)))
    return svg > 0.0 and svg > json_q


# ---------------------------------------------------------------------- Dubins --
def _arc_points(pose: Sequence[float], word: str, segments: Sequence[float], k: float) -> list[tuple[float, float]]:
    """Points of a Dubins path driven from ``pose`` (closed forms; arcs every ARC_STEP rad)."""
    x, y, th = pose
    pts = [(x, y)]
    for kind, length in zip(word, segments):
        if length <= 0.0:
            continue
        if kind == "S":
            x, y = x + length * math.cos(th), y + length * math.sin(th)
            pts.append((x, y))
            continue
        sign = 1.0 if kind == "L" else -1.0
        n = max(2, math.ceil(k * length / ARC_STEP))
        for j in range(1, n + 1):
            s = length * j / n
            chord = 2.0 * math.sin(0.5 * k * s) / k
            mid = th + 0.5 * sign * k * s
            pts.append((x + chord * math.cos(mid), y + chord * math.sin(mid)))
        chord = 2.0 * math.sin(0.5 * k * length) / k
        mid = th + 0.5 * sign * k * length
        x, y, th = x + chord * math.cos(mid), y + chord * math.sin(mid), th + sign * k * length
    return pts


def dubins_points(
    start: Sequence[float],
    vias: Sequence[Sequence[float]],
    goal: Sequence[float],
    k: float,
    word: str = "",
    headings: Sequence[float] = (),
) -> list[tuple[float, float]]:
    """The answer's Dubins reference as points: its ``word`` for two poses, legs at ``headings`` via points."""
    from smoothpath.core.dubins import dubins_shortest, dubins_words

    poses = [tuple(start)] + [(v[0], v[1], h) for v, h in zip(vias, headings)] + [tuple(goal)]
    pts: list[tuple[float, float]] = []
    for a, b in zip(poses[:-1], poses[1:]):
        path = None
        if not vias and word:
            path = dubins_words(a, b, k).get(word)
        if path is None:
            path = dubins_shortest(a, b, k)
        leg = _arc_points(a, path.word, path.segment_lengths, k)
        pts.extend(leg if not pts else leg[1:])
    return pts


# --------------------------------------------------------------------- drawing --
def _nice_step(span: float, target: float = 10.0) -> float:
    if not (span > 0.0 and math.isfinite(span)):
        return 1.0
    raw = span / target
    mag = 10.0 ** math.floor(math.log10(raw))
    f = raw / mag
    return (1 if f < 1.5 else 2 if f < 3.5 else 5 if f < 7.5 else 10) * mag


def _tick(value: float, step: float) -> str:
    digits = max(0, min(6, -math.floor(math.log10(step) + 1e-9)))
    text = f"{value:.{digits}f}"
    return text[1:] if text.startswith("-") and float(text) == 0.0 else text


def _num(value: float, digits: int = 4) -> str:
    if value == 0.0:
        return "0"
    if 10.0**digits <= abs(value) < 1e9:
        return f"{value:.0f}"
    if 1e-3 <= abs(value) < 1e9:
        return f"{value:.{digits}g}"
    return f"{value:.{max(0, digits - 2)}e}"


class _View:
    """World (m, y up) to SVG px (y down) with one scale for both axes."""

    def __init__(self, box: tuple[float, float, float, float], width: int, height: int) -> None:
        x0, y0, x1, y1 = box
        self.left, self.top = MARGIN["left"], MARGIN["top"]
        self.pw = width - MARGIN["left"] - MARGIN["right"]
        self.ph = height - MARGIN["top"] - MARGIN["bottom"]
        w, h = max(x1 - x0, 2.0), max(y1 - y0, 2.0)
        self.scale = min(self.pw / (w * (1 + 2 * FIT_PAD)), self.ph / (h * (1 + 2 * FIT_PAD)))
        self.cx, self.cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)

    def sx(self, x: float) -> float:
        return self.left + 0.5 * self.pw + (x - self.cx) * self.scale

    def sy(self, y: float) -> float:
        return self.top + 0.5 * self.ph - (y - self.cy) * self.scale

    def world(self) -> tuple[float, float, float, float]:
        hw, hh = 0.5 * self.pw / self.scale, 0.5 * self.ph / self.scale
        return self.cx - hw, self.cy - hh, self.cx + hw, self.cy + hh


def _d(points: Iterable[Sequence[float]], view: _View) -> str:
    return "".join(f"{'L' if i else 'M'}{view.sx(x):.2f} {view.sy(y):.2f}" for i, (x, y) in enumerate(points))


def _pose_arrow(out: list[str], view: _View, pose: Sequence[float], cls: str) -> None:
    x, y = view.sx(pose[0]), view.sy(pose[1])
    ux, uy = math.cos(pose[2]), -math.sin(pose[2])
    tx, ty = x + ux * ARROW_PX, y + uy * ARROW_PX
    bx, by = tx - ux * 12, ty - uy * 12
    out.append(f'<g class="pose {cls}" id="{cls}">')
    out.append(f'<line class="shaft" x1="{x:.2f}" y1="{y:.2f}" x2="{tx - ux * 8:.2f}" y2="{ty - uy * 8:.2f}"/>')
    out.append(
        f'<path class="head" d="M{tx:.2f} {ty:.2f}L{bx - uy * 6:.2f} {by + ux * 6:.2f}'
        f'L{bx + uy * 6:.2f} {by - ux * 6:.2f}Z"/>'
    )
    out.append(f'<circle class="body" cx="{x:.2f}" cy="{y:.2f}" r="7"/>')
    out.append(
        f'<text class="pose-label" x="{x - uy * 14 - ux * 10:.2f}" y="{y + ux * 14 - uy * 10 + 4:.2f}" '
        f'text-anchor="middle">{cls}</text></g>'
    )


def render_plan_svg(body: Any, answer: dict[str, Any], width: int = WIDTH, height: int = HEIGHT) -> str:
    """The SVG document of a /plan ``answer`` (with samples) to the request ``body``."""
    start = (body.start.x, body.start.y, body.start.heading)
    goal = (body.goal.x, body.goal.y, body.goal.heading)
    vias = [(w.x, w.y) for w in body.waypoints]
    k = float(answer["parameters"]["max_curvature"])
    dub = answer["dubins"]
    ref = dubins_points(start, vias, goal, k, dub["word"], dub["waypoint_headings"])
    xs = [float(v) for v in answer["samples"]["x"]]
    ys = [float(v) for v in answer["samples"]["y"]]
    path = list(zip(xs, ys))
    avoid: Any = answer.get("avoidance")  # JSON
    if avoid is not None and avoid["method"] == "route":
        ref = []  # the Dubins reference does not go around the obstacles: not drawn
    polygons = _polygons(body)
    everything = path + ref + [start[:2], goal[:2], *vias] + [p for _, rings in polygons for r in rings for p in r]
    box = (
        min(p[0] for p in everything),
        min(p[1] for p in everything),
        max(p[0] for p in everything),
        max(p[1] for p in everything),
    )
    view = _View(box, width, height)

    out = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" '
        f'viewBox="0 0 {width} {height}" class="smoothpath-plan">'
    ]
    length, dlen = float(answer["length"]), float(dub["length"])
    ratio = length / dlen if dlen > 0 else 1.0
    dword = dub["word"] or "route"
    title = (
        f"smoothpath {answer['word']}: {_num(length, 6)} m; Dubins {dword} {_num(dlen, 6)} m (ratio {_num(ratio, 5)})"
    )
    par, checks = answer["parameters"], answer["checks"]
    asked = body.limits

    def bound(value: float, unit: str, given: float | None) -> str:
        return f"≤ {_num(value)} {unit}" + ("" if given is not None else " (none set: the transition's)")

    accel = par["max_curvature_accel"]
    accel_text = (
        bound(accel, "1/m³", asked.max_curvature_accel) if accel is not None else "unbounded (clothoid transitions)"
    )
    family = f"ramp (r {_num(par['ramp_length'])} m), " if par.get("family") == "ramp" else ""
    caption = (
        f"κmax {_num(par['max_curvature'])} 1/m, "
        f"|dκ/ds| {bound(par['max_curvature_rate'], '1/m²', asked.max_curvature_rate)}, "
        f"|d²κ/ds²| {accel_text}, {family}c {_num(par['c'])}"
    )
    checked = (
        f"within limits: {'yes' if checks['within_limits'] else 'NO'}; end error "
        f"{_num(checks['end_position_error'], 2)} m, {_num(checks['end_heading_error'], 2)} rad; "
        f"solve {_num(answer['solve_time_ms'], 3)} ms"
    )
    if checks.get("min_clearance") is not None:
        checked += (
            f"; clearance ≥ {_num(checks['min_clearance'], 4)} m (asked {_num(avoid['clearance'], 4)} m, "
            f"{avoid['method']})"
        )
    out.append(f"<title>{escape(title)}</title>")
    out.append(f"<desc>{escape(caption)}; {escape(checked)}</desc>")
    out.append(f"<style>{_STYLE}</style>")
    out.append(f'<rect class="bg" width="{width}" height="{height}"/>')
    out.append(f'<text class="title" x="{MARGIN["left"]}" y="20">{escape(title)}</text>')
    out.append(f'<text class="caption" x="{MARGIN["left"]}" y="38">{escape(caption)}</text>')
    out.append(f'<text class="caption" x="{MARGIN["left"]}" y="54">{escape(checked)}</text>')

    # grid in metres
    left, top, pw, ph = view.left, view.top, view.pw, view.ph
    out.append(
        f'<defs><clipPath id="plot-clip"><rect x="{left}" y="{top}" width="{pw}" height="{ph}"/></clipPath></defs>'
    )
    out.append(f'<g class="grid"><rect class="plot-area" x="{left}" y="{top}" width="{pw}" height="{ph}"/>')
    wx0, wy0, wx1, wy1 = view.world()
    step = _nice_step(max(wx1 - wx0, wy1 - wy0), 10)
    i = math.ceil(wx0 / step)
    while i * step <= wx1 + 1e-9 * step:
        x = i * step
        px = view.sx(x)
        cls = "axis" if i == 0 else "gridline"
        out.append(f'<line class="{cls}" x1="{px:.2f}" y1="{top}" x2="{px:.2f}" y2="{top + ph}"/>')
        out.append(f'<text class="tick" x="{px:.2f}" y="{top + ph + 13}" text-anchor="middle">{_tick(x, step)}</text>')
        i += 1
    j = math.ceil(wy0 / step)
    while j * step <= wy1 + 1e-9 * step:
        y = j * step
        py = view.sy(y)
        cls = "axis" if j == 0 else "gridline"
        out.append(f'<line class="{cls}" x1="{left}" y1="{py:.2f}" x2="{left + pw}" y2="{py:.2f}"/>')
        out.append(f'<text class="tick" x="{left - 5}" y="{py + 4:.2f}" text-anchor="end">{_tick(y, step)}</text>')
        j += 1
    out.append(f'<text class="axis-title" x="{left + pw}" y="{top + ph + 26}" text-anchor="end">x (m)</text>')
    out.append(f'<text class="axis-title" x="4" y="{top + 10}">y (m)</text>')
    out.append(f'<text class="tick" x="{left + 6}" y="{top + ph - 6}">grid {_tick(step, step)} m</text></g>')

    # the drawing, clipped to the plot area
    out.append('<g clip-path="url(#plot-clip)">')
    for cls, rings in polygons:
        d = "".join(_d(r, view) + "Z" for r in rings)
        out.append(f'<path class="{cls}" d="{d}"/>')
    if ref:
        out.append(f'<path id="dubins-path" class="dubins" d="{_d(ref, view)}"/>')
    out.append(f'<path id="smooth-path" class="smooth" data-points="{len(path)}" d="{_d(path, view)}"/>')
    for n, (vx, vy) in enumerate(vias, 1):
        out.append(
            f'<g class="via-point"><circle class="via" cx="{view.sx(vx):.2f}" cy="{view.sy(vy):.2f}" r="7"/>'
            f'<text class="via-label" x="{view.sx(vx) + 9:.2f}" y="{view.sy(vy) - 8:.2f}">{n}</text></g>'
        )
    _pose_arrow(out, view, start, "start")
    _pose_arrow(out, view, goal, "goal")
    if checks.get("min_clearance_s") is not None and path:
        s_ = [float(v) for v in answer["samples"]["s"]]
        i = min(range(len(s_)), key=lambda j: abs(s_[j] - checks["min_clearance_s"]))
        r = max(4.0, min(60.0, checks["min_clearance"] * view.scale))
        out.append(
            f'<circle id="clearance-mark" class="clearance-mark" cx="{view.sx(path[i][0]):.2f}" '
            f'cy="{view.sy(path[i][1]):.2f}" r="{r:.2f}"><title>nearest: {escape(str(avoid.get("nearest")))}'
            "</title></circle>"
        )
    out.append("</g>")

    # legend, bottom left under the plot
    lx, ly = left, height - 8
    items = [("smooth path", 'class="smooth"')] + ([("Dubins reference", 'class="dubins"')] if ref else [])
    if any(cls == "obstacle" for cls, _ in polygons):
        items.append(("obstacle", 'class="obstacle" stroke-width="6"'))
    if any(cls == "keep-in" for cls, _ in polygons):
        items.append(("keep-in", 'class="keep-in"'))
    for label, cls in items:
        out.append(
            f'<line {cls} x1="{lx}" y1="{ly - 4}" x2="{lx + 22}" y2="{ly - 4}"/>'
            f'<text class="legend" x="{lx + 27}" y="{ly}">{escape(label)}</text>'
        )
        lx += 40 + 7 * len(label)
    out.append("</svg>")
    return "\n".join(out) + "\n"


def _polygons(body: Any) -> list[tuple[str, list[list[tuple[float, ...]]]]]:
    """(css class, rings) of the request's obstacles (each polygon of a MultiPolygon) and keep_in."""
    out = []
    for ob in getattr(body, "obstacles", None) or []:
        for poly in [ob.coordinates] if ob.type == "Polygon" else ob.coordinates:
            out.append(("obstacle", [[tuple(p) for p in ring] for ring in poly]))
    keep = getattr(body, "keep_in", None)
    if keep is not None:
        out.append(("keep-in", [[tuple(p) for p in ring] for ring in keep.coordinates]))
    return out


def svg_response(body: Any, answer: dict[str, Any]) -> Response:
    """The SVG answer of POST /plan (``Vary: Accept``: the same URL also answers JSON).

    The answer is checked for NaN/Infinity first, as the JSON answer is
    (:class:`~service.responses.NonFiniteOutputError` becomes a 500).
    """
    check_finite(answer)
    return Response(
        render_plan_svg(body, answer),
        media_type=SVG_MEDIA_TYPE,
        headers={"Vary": "Accept", "Content-Disposition": 'inline; filename="smoothpath-plan.svg"'},
    )
