// SVG drawing helpers of the planner page: an equal-scale plane view with a metre
// grid, pose arrows, and arc-length charts. No library; service/svg.py draws the
// same plane view on the server (GET-free: POST /plan?format=svg).

export const NS = "http://www.w3.org/2000/svg";

export function el(tag, attrs = {}, parent = null) {
  const node = document.createElementNS(NS, tag);
  for (const [key, value] of Object.entries(attrs)) {
    if (value !== null && value !== undefined) node.setAttribute(key, String(value));
  }
  if (parent) parent.appendChild(node);
  return node;
}

export function text(parent, x, y, content, attrs = {}) {
  const node = el("text", { x, y, ...attrs }, parent);
  node.textContent = content;
  return node;
}

export function clear(node) {
  while (node.firstChild) node.removeChild(node.firstChild);
}

/** A "nice" step (1, 2 or 5 times a power of ten) giving about `target` intervals over `range`. */
export function niceStep(range, target = 8) {
  if (!(range > 0) || !Number.isFinite(range)) return 1;
  const raw = range / target;
  const mag = Math.pow(10, Math.floor(Math.log10(raw)));
  const f = raw / mag;
  return (f < 1.5 ? 1 : f < 3.5 ? 2 : f < 7.5 ? 5 : 10) * mag;
}

/** A tick label: no trailing zeros, no "-0", rounded to the step's precision. */
export function tickLabel(value, step) {
  const digits = Math.max(0, Math.min(6, -Math.floor(Math.log10(step) + 1e-9)));
  const out = value.toFixed(digits);
  return /^-0(\.0*)?$/.test(out) ? out.slice(1) : out;
}

/** Format a number for the page: `digits` significant digits, no exponent for usual sizes. */
export function fmt(value, digits = 4) {
  if (value === null || value === undefined || !Number.isFinite(value)) return "–";
  if (value === 0) return "0";
  const a = Math.abs(value);
  if (a >= 1e-3 && a < 1e6) return String(Number(value.toPrecision(digits)));
  return value.toExponential(Math.max(0, digits - 2));
}

/** Bounding box of [x, y] points (or null when there are none). */
export function bbox(points) {
  let x0 = Infinity, y0 = Infinity, x1 = -Infinity, y1 = -Infinity;
  for (const [x, y] of points) {
    if (!Number.isFinite(x) || !Number.isFinite(y)) continue;
    if (x < x0) x0 = x; if (x > x1) x1 = x;
    if (y < y0) y0 = y; if (y > y1) y1 = y;
  }
  return x0 <= x1 ? { x0, y0, x1, y1 } : null;
}

/** World (m, y up) <-> screen (px, y down), the same scale on both axes. */
export class View {
  constructor(width, height, margin = { left: 46, right: 12, top: 12, bottom: 28 }) {
    this.width = width; this.height = height; this.margin = margin;
    this.scale = 10; this.cx = 0; this.cy = 0;
  }
  get plot() {
    const m = this.margin;
    return { left: m.left, top: m.top, width: this.width - m.left - m.right, height: this.height - m.top - m.bottom };
  }
  /** Fit the box `b` (m) with a relative pad; a degenerate box gets at least `minSpan` m. */
  fit(b, pad = 0.08, minSpan = 2) {
    const p = this.plot;
    const w = Math.max(b.x1 - b.x0, minSpan), h = Math.max(b.y1 - b.y0, minSpan);
    this.scale = Math.min(p.width / (w * (1 + 2 * pad)), p.height / (h * (1 + 2 * pad)));
    this.cx = 0.5 * (b.x0 + b.x1); this.cy = 0.5 * (b.y0 + b.y1);
  }
  resize(width, height) { this.width = width; this.height = height; }
  sx(x) { const p = this.plot; return p.left + 0.5 * p.width + (x - this.cx) * this.scale; }
  sy(y) { const p = this.plot; return p.top + 0.5 * p.height - (y - this.cy) * this.scale; }
  wx(px) { const p = this.plot; return this.cx + (px - p.left - 0.5 * p.width) / this.scale; }
  wy(py) { const p = this.plot; return this.cy - (py - p.top - 0.5 * p.height) / this.scale; }
  /** The world box shown in the plot area. */
  world() {
    const p = this.plot;
    return { x0: this.wx(p.left), x1: this.wx(p.left + p.width), y0: this.wy(p.top + p.height), y1: this.wy(p.top) };
  }
  contains(b) {
    const w = this.world();
    return b.x0 >= w.x0 && b.x1 <= w.x1 && b.y0 >= w.y0 && b.y1 <= w.y1;
  }
}

/** SVG path data "M x y L x y ..." of world points in `view` (px rounded to 0.01). */
export function pathData(points, view) {
  let d = "";
  for (let i = 0; i < points.length; i++) {
    d += (i ? "L" : "M") + view.sx(points[i][0]).toFixed(2) + " " + view.sy(points[i][1]).toFixed(2);
  }
  return d;
}

/**
 * The metre grid of the plot area with labelled lines, axis titles, and a clip path `clipId`.
 * `labels` ({x(value, step), y(value, step), xTitle, yTitle, note}) relabels the ticks (e.g. with
 * longitude and latitude for a geographic answer); the lines stay on the metre grid.
 */
export function drawGrid(svg, view, clipId, labels = null) {
  const p = view.plot, w = view.world();
  const g = el("g", { class: "grid" }, svg);
  const defs = el("defs", {}, g);
  const clip = el("clipPath", { id: clipId }, defs);
  el("rect", { x: p.left, y: p.top, width: p.width, height: p.height }, clip);
  el("rect", { x: p.left, y: p.top, width: p.width, height: p.height, class: "plot-area" }, g);
  const step = niceStep(Math.max(w.x1 - w.x0, w.y1 - w.y0), 10);
  for (let x = Math.ceil(w.x0 / step) * step; x <= w.x1 + 1e-9 * step; x += step) {
    const px = view.sx(x);
    el("line", { x1: px, y1: p.top, x2: px, y2: p.top + p.height, class: Math.abs(x) < step * 1e-6 ? "axis" : "gridline" }, g);
    text(g, px, p.top + p.height + 13, labels ? labels.x(x, step) : tickLabel(x, step), { class: "tick x-tick", "text-anchor": "middle" });
  }
  for (let y = Math.ceil(w.y0 / step) * step; y <= w.y1 + 1e-9 * step; y += step) {
    const py = view.sy(y);
    el("line", { x1: p.left, y1: py, x2: p.left + p.width, y2: py, class: Math.abs(y) < step * 1e-6 ? "axis" : "gridline" }, g);
    const label = labels ? labels.y(y, step) : tickLabel(y, step);
    if (labels) text(g, p.left + 4, py - 3, label, { class: "tick y-tick" });
    else text(g, p.left - 5, py + 4, label, { class: "tick y-tick", "text-anchor": "end" });
  }
  text(g, p.left + p.width, p.top + p.height + 25, labels ? labels.xTitle : "x (m)", { class: "axis-title", "text-anchor": "end" });
  text(g, 4, p.top + 10, labels ? labels.yTitle : "y (m)", { class: "axis-title" });
  const note = `grid ${tickLabel(step, step)} m` + (labels && labels.note ? `; ${labels.note}` : "");
  text(g, p.left + 6, p.top + p.height - 6, note, { class: "tick grid-step" });
  return g;
}

/** A pose arrow: a disc at the position and a shaft of `length` px along the heading to a knob. */
export function drawPose(parent, view, pose, cls, label, length = 46) {
  const g = el("g", { class: `pose ${cls}` }, parent);
  const x = view.sx(pose.x), y = view.sy(pose.y);
  const ux = Math.cos(pose.heading), uy = -Math.sin(pose.heading);
  const tx = x + ux * length, ty = y + uy * length;
  el("line", { x1: x, y1: y, x2: tx - ux * 8, y2: ty - uy * 8, class: "shaft" }, g);
  const hx = tx, hy = ty, bx = tx - ux * 12, by = ty - uy * 12;
  el("path", { d: `M${hx} ${hy}L${bx - uy * 6} ${by + ux * 6}L${bx + uy * 6} ${by - ux * 6}Z`, class: "head" }, g);
  const body = el("circle", { cx: x, cy: y, r: 7, class: "body" }, g);
  const knob = el("circle", { cx: tx, cy: ty, r: 9, class: "knob" }, g);
  text(g, x - uy * 14 - ux * 10, y + ux * 14 - uy * 10 + 4, label, { class: "pose-label", "text-anchor": "middle" });
  return { g, body, knob };
}

/**
 * A chart of `series` ({s, v}) against arc length: symmetric y range covering the
 * data and the limit (drawn as dashed lines at +-limit), ticks, title, `marks`
 * (vertical lines at arc lengths, e.g. via points); an `implied` limit (none was asked) is drawn grey.
 */
export function drawChart(svg, width, height, { s, v, limit, limitLabel, title, marks = [], xTitle = "", implied = false }) {
  clear(svg);
  svg.setAttribute("viewBox", `0 0 ${width} ${height}`);
  svg.setAttribute("width", width); svg.setAttribute("height", height);
  const m = { left: 56, right: 14, top: 20, bottom: 22 };
  const pw = width - m.left - m.right, ph = height - m.top - m.bottom;
  const L = s.length ? s[s.length - 1] : 1;
  let vmax = 0;
  for (const value of v) vmax = Math.max(vmax, Math.abs(value));
  const ymax = Math.max(vmax, Number.isFinite(limit) ? limit : 0, 1e-12) * 1.15;
  const X = (x) => m.left + (x / (L || 1)) * pw;
  const Y = (y) => m.top + ph / 2 - (y / ymax) * (ph / 2);
  el("rect", { x: m.left, y: m.top, width: pw, height: ph, class: "plot-area" }, svg);
  const xs = niceStep(L || 1, 8);
  for (let x = 0; x <= L + 1e-9 * xs; x += xs) {
    el("line", { x1: X(x), y1: m.top, x2: X(x), y2: m.top + ph, class: "gridline" }, svg);
    text(svg, X(x), m.top + ph + 14, tickLabel(x, xs), { class: "tick", "text-anchor": "middle" });
  }
  const ys = niceStep(2 * ymax, 4);
  for (let y = Math.ceil(-ymax / ys) * ys; y <= ymax + 1e-9 * ys; y += ys) {
    el("line", { x1: m.left, y1: Y(y), x2: m.left + pw, y2: Y(y), class: Math.abs(y) < ys * 1e-6 ? "axis" : "gridline" }, svg);
    text(svg, m.left - 5, Y(y) + 4, tickLabel(y, ys), { class: "tick", "text-anchor": "end" });
  }
  for (const mark of marks) el("line", { x1: X(mark), y1: m.top, x2: X(mark), y2: m.top + ph, class: "via-mark" }, svg);
  if (Number.isFinite(limit)) {
    for (const sign of [1, -1]) el("line", { x1: m.left, y1: Y(sign * limit), x2: m.left + pw, y2: Y(sign * limit), class: implied ? "limit implied" : "limit" }, svg);
  }
  let d = "";
  for (let i = 0; i < s.length; i++) d += (i ? "L" : "M") + X(s[i]).toFixed(2) + " " + Y(v[i]).toFixed(2);
  el("path", { d, class: "series", "data-points": s.length }, svg);
  const heading = text(svg, m.left, 13, title, { class: "chart-title" });
  if (limitLabel) {
    // the limit's value beside the title (measured once the title is laid out); without a finite
    // limit the label alone (e.g. an unbounded acceleration)
    const x = m.left + (heading.getComputedTextLength ? heading.getComputedTextLength() : 8 * title.length) + 14;
    text(svg, x, 13, Number.isFinite(limit) ? `limit ${limitLabel}` : limitLabel,
      { class: implied || !Number.isFinite(limit) ? "limit-label implied" : "limit-label" });
  }
  if (xTitle) text(svg, m.left - 5, m.top + ph + 14, xTitle, { class: "axis-title", "text-anchor": "end" });
  const cursor = el("line", { x1: 0, y1: m.top, x2: 0, y2: m.top + ph, class: "cursor", visibility: "hidden" }, svg);
  const readout = text(svg, m.left + pw, 13, "", { class: "readout", "text-anchor": "end" });
  return { X, Y, L, m, pw, ph, cursor, readout, toS: (px) => ((px - m.left) / pw) * L };
}
