"""docs/geographic.md's mission end to end: its request, planned by the service, answered as GeoJSON
(valid, per the geojson package), the figures the page quotes, and the picture of that answer
(docs/img/geographic-mission.png), drawn here with matplotlib from the GeoJSON alone.

The picture is drawn on every run (into the test's temporary folder); with
SMOOTHPATH_WRITE_DOCS_IMAGES=1 it is written over docs/img/geographic-mission.png too.
"""

from __future__ import annotations

import json
import math
import os
import re
from pathlib import Path

import geojson
import pytest

ROOT = Path(__file__).resolve().parents[2]
DOC = ROOT / "docs" / "geographic.md"
IMAGE = ROOT / "docs" / "img" / "geographic-mission.png"


def _request() -> dict:
    """The first JSON block under the doc's "A mission end to end" heading."""
    text = DOC.read_text(encoding="utf-8")
    section = text.split("## A mission end to end", 1)[1]
    block = re.search(r"```json\n(.*?)```", section, re.S)
    assert block, "no JSON request in the mission section"
    return json.loads(block.group(1))


def draw(doc: dict, path: Path) -> None:
    """The FeatureCollection ``doc`` as a PNG: [lon, lat] axes at the mission's aspect (a degree of
    longitude is cos(lat) of a degree of latitude), the path, start and goal with their courses, via points."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    features = {f["id"]: f for f in doc["features"]}
    line = features["path"]["geometry"]["coordinates"]
    lon = [p[0] for p in line]
    lat = [p[1] for p in line]
    lat0 = 0.5 * (min(lat) + max(lat))
    fig, ax = plt.subplots(figsize=(7.2, 8.0), dpi=110)
    ax.set_aspect(1.0 / math.cos(math.radians(lat0)))
    ax.plot(lon, lat, color="#1f5fbf", lw=2.2, label="path (LineString)", zorder=2)
    span = max(max(lat) - min(lat), (max(lon) - min(lon)) * math.cos(math.radians(lat0)))
    xs, ys = list(lon), list(lat)
    for name, colour in (("start", "#1a8f3a"), ("goal", "#c0392b")):
        f = features[name]
        x, y = f["geometry"]["coordinates"]
        c = math.radians(f["properties"]["course"])
        d = 0.08 * span
        tip = (x + d * math.sin(c) / math.cos(math.radians(y)), y + d * math.cos(c))
        ax.annotate(
            "",
            xy=tip,
            xytext=(x, y),
            arrowprops={"arrowstyle": "-|>", "color": colour, "lw": 2.2, "mutation_scale": 18},
            zorder=3,
        )
        ax.plot([x], [y], "o", color=colour, ms=9, zorder=4, label=f"{name} (course {f['properties']['course']:g}°)")
        xs.append(tip[0])
        ys.append(tip[1])
    vias = [f for f in doc["features"] if f["properties"]["role"] == "via"]
    for i, f in enumerate(vias):
        x, y = f["geometry"]["coordinates"]
        ax.plot([x], [y], "o", color="#7b3fa0", ms=8, zorder=4, label="via point" if i == 0 else None)
    # a 1 km scale bar along the bottom
    km_lon = 1000.0 / (111_320.0 * math.cos(math.radians(lat0)))
    x0, y0 = min(lon), min(lat) - 0.05 * span
    ax.plot([x0, x0 + km_lon], [y0, y0], color="black", lw=3)
    ax.text(x0 + km_lon / 2, y0 + 0.01 * span, "1 km", ha="center", va="bottom", fontsize=9)
    props = features["path"]["properties"]
    ax.set_title(
        f"GeoJSON answer: {props['word']}, {props['length']:.1f} m "
        f"(Dubins {props['dubins_length']:.1f} m)\n{props['projection']}",
        fontsize=8.5,
    )
    pad = 0.06 * span
    ax.set_xlim(min(xs) - pad / math.cos(math.radians(lat0)), max(xs) + pad / math.cos(math.radians(lat0)))
    ax.set_ylim(min(ys) - 1.5 * pad, max(ys) + pad)
    ax.set_xlabel("longitude (°E)")
    ax.set_ylabel("latitude (°N)")
    ax.grid(True, color="#e6e9ee")
    ax.ticklabel_format(useOffset=False, style="plain")
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, metadata={"Software": None})
    plt.close(fig)


def test_the_docs_mission_end_to_end(client, tmp_path):
    body = _request()
    assert body["frame"] == "wgs84"
    r = client.post("/plan", json=body, headers={"Accept": "application/geo+json"})
    assert r.status_code == 200, r.text
    obj = geojson.loads(r.text)
    assert obj.is_valid, obj.errors()
    doc = r.json()
    answer = client.post("/plan", json=body).json()
    text = DOC.read_text(encoding="utf-8")
    # the figures the page quotes are the service's
    for quoted in (
        f"{answer['length']:.1f} m",
        f"{answer['dubins']['length']:.1f} m",
        answer["word"],
        answer["frame"]["projection"],
        f"{answer['frame']['half_width']:.0f} m",
        f"{answer['frame']['scale_error_bound']:.1e}",
        f"{answer['guidance']['duration']:.0f} s",
    ):
        assert quoted in text, f"docs/geographic.md does not quote {quoted!r}"
    s = answer["samples"]
    assert abs(s["lat"][-1] - body["goal"]["lat"]) < 1e-9 and abs(s["lon"][-1] - body["goal"]["lon"]) < 1e-9
    out = tmp_path / "geographic-mission.png"
    draw(doc, out)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 20_000
    if os.environ.get("SMOOTHPATH_WRITE_DOCS_IMAGES") == "1":
        IMAGE.parent.mkdir(parents=True, exist_ok=True)
        IMAGE.write_bytes(out.read_bytes())
    assert IMAGE.is_file() and IMAGE.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", (
        "docs/img/geographic-mission.png is missing: run this test with SMOOTHPATH_WRITE_DOCS_IMAGES=1"
    )
    assert "img/geographic-mission.png" in text


@pytest.mark.parametrize(
    "snippet",
    ["from smoothpath.client import Client", "format=geojson", "application/geo+json", "MAX_HALF_WIDTH_M", "8985.3 m"],
)
def test_the_doc_covers_its_subjects(snippet):
    assert snippet in DOC.read_text(encoding="utf-8")
