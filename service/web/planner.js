// The planner page: state, interaction, requests to the service's own POST /plan and
// POST /profile, and drawing. Plain JavaScript modules, no build step, no network
// beyond the service that served the page. Units: m, rad (degrees in the pose
// fields), 1/m.

import { dubinsReference } from "./dubins.js";
import { GeoView, degreeDigits } from "./geo.js";
import { View, bbox, clear, drawChart, drawGrid, drawPose, el, fmt, pathData, text } from "./plot.js";

const $ = (id) => document.getElementById(id);
const DEG = Math.PI / 180;
const SAMPLES = 600; // samples of the path asked from /plan
const RAMP_SAMPLES = 2400; // ... with ramps, whose ramp lengths are short: enough to draw their acceleration
const PLAN_DELAY_MS = 90; // debounce of re-planning while things change
const DRAG_DELAY_MS = 40;
const FAMILY_DELAY_MS = 200;
const FAMILY_PATHS = 5; // turn paths drawn per branch in the turn-family view
const DEFAULTS = {
  start: { x: 10, y: 0, heading: 30 * DEG }, // the paper's Figure 13 poses
  goal: { x: 0, y: 10, heading: 60 * DEG },
};
// The geographic frame's default mission (about 700 m across Zurich) and limits that suit it.
const GEO_DEFAULTS = {
  start: { lat: 47.3686, lon: 8.5392, course: 45 },
  goal: { lat: 47.3712, lon: 8.5468, course: 120 },
  limits: { kmax: 0.05, rate: 0.005 },
};

// Log-scale sliders (0..1000) for the limits and the speed; c is linear.
const SLIDERS = {
  kmax: { lo: 0.01, hi: 10 },
  rate: { lo: 0.01, hi: 100 },
  accel: { lo: 0.01, hi: 1000 },
  speed: { lo: 0.1, hi: 100 },
};

const state = {
  start: { ...DEFAULTS.start },
  goal: { ...DEFAULTS.goal },
  vias: [],
  obstacles: [], // each a ring of [x, y] corners (m), without the closing position (in wgs84: their plane images)
  keepIn: null, // the keep-in boundary: a ring of [x, y] corners, or null
  localMap: null, // the local frame's obstacles and keep-in boundary while the page is in wgs84
  raw: {}, // pose fields holding something that is not a number: sent as typed, the service says what is wrong
  answer: null, // last good /plan answer
  planned: null, // the request it answers
  dubins: null, // the Dubins reference drawn for it (dubins.js)
  roundTripMs: null,
  drag: null,
  hover: null, // sample index under the chart cursor
  fitPending: true,
  family: null,
  frame: "local", // "local" or "wgs84": in wgs84, `geo` holds the poses and start/goal/vias their plane images
  geo: { start: { ...GEO_DEFAULTS.start }, goal: { ...GEO_DEFAULTS.goal }, vias: [], obstacles: [], keepIn: null },
  geoView: null, // the plane of the mission (geo.js), centred as the service centres it
  geoTouched: false, // the geographic limits were set once
};

const view = new View(800, 540);
const familyView = new View(800, 420);

// ---------------------------------------------------------------- request body --

/** What the user typed: a number when it is one, null when empty, else the text itself. */
function typed(value) {
  const v = String(value).trim();
  if (v === "") return null;
  const n = Number(v);
  return Number.isFinite(n) ? n : v;
}

function limitsBody() {
  const limits = { max_curvature: typed($("kmax").value) };
  if ($("rate-on").checked) limits.max_curvature_rate = typed($("rate").value);
  if ($("accel-on").checked) limits.max_curvature_accel = typed($("accel").value);
  return limits;
}

function shapeBody() {
  const shape = { c: $("c-auto").checked ? "auto" : typed($("c").value) };
  if ($("shape-family").value !== "bump") shape.family = $("shape-family").value; // bump: the default, not sent
  return shape;
}

function geoPoseBody(name) {
  const pose = state.geo[name], raw = state.raw;
  return {
    lat: `${name}.x` in raw ? raw[`${name}.x`] : pose.lat,
    lon: `${name}.y` in raw ? raw[`${name}.y`] : pose.lon,
    course: `${name}.heading` in raw ? raw[`${name}.heading`] : pose.course,
  };
}

function poseBody(name) {
  if (state.frame === "wgs84") return geoPoseBody(name);
  const pose = state[name], raw = state.raw;
  return {
    x: `${name}.x` in raw ? raw[`${name}.x`] : pose.x,
    y: `${name}.y` in raw ? raw[`${name}.y`] : pose.y,
    heading: `${name}.heading` in raw ? raw[`${name}.heading`] : pose.heading,
  };
}

function planBody(sampleCount = $("shape-family").value === "ramp" ? RAMP_SAMPLES : SAMPLES) {
  const body = {
    start: poseBody("start"),
    goal: poseBody("goal"),
    limits: limitsBody(),
    shape: shapeBody(),
    speed: typed($("speed").value),
    sampling: { count: sampleCount },
  };
  if (state.frame === "wgs84") {
    body.frame = "wgs84";
    if (state.geo.vias.length) body.waypoints = state.geo.vias.map((v) => ({ lat: v.lat, lon: v.lon }));
  } else if (state.vias.length) body.waypoints = state.vias.map((v) => ({ x: v.x, y: v.y }));
  if (state.frame === "wgs84") { // the map in [lon, lat], as the page keeps it
    if (state.geo.obstacles.length) body.obstacles = state.geo.obstacles.map((ring) => geoPolygon(lonLat(ring)));
    if (state.geo.keepIn) body.keep_in = geoPolygon(lonLat(state.geo.keepIn));
  } else {
    if (state.obstacles.length) body.obstacles = state.obstacles.map((ring) => geoPolygon(ring));
    if (state.keepIn) body.keep_in = geoPolygon(state.keepIn);
  }
  if (state.obstacles.length || state.keepIn) body.clearance = typed($("clearance").value);
  return body;
}

/** A GeoJSON Polygon of a ring of corners (closed: the first corner repeated at the end). */
function geoPolygon(ring) {
  return { type: "Polygon", coordinates: [[...ring.map((p) => [p[0], p[1]]), [ring[0][0], ring[0][1]]]] };
}

/** [lon, lat] positions (RFC 7946 order) of a ring of {lat, lon} corners. */
function lonLat(ring) {
  return ring.map((p) => [p.lon, p.lat]);
}

// ------------------------------------------------------------- geographic frame --

/** Centre the plane on the mission (or on the answer's stated centre) and place the poses and the
 * map in it (the service counts the map's corners in the centre too). */
function placeGeo(centre = null) {
  const g = state.geo;
  const corners = [...g.obstacles.flat(), ...(g.keepIn || [])];
  state.geoView = centre ? new GeoView(centre.lat, centre.lon) : GeoView.around([g.start, g.goal, ...g.vias, ...corners]);
  const v = state.geoView;
  for (const name of ["start", "goal"]) {
    const p = g[name], q = v.toPlane(p.lat, p.lon);
    state[name] = { x: q.x, y: q.y, heading: v.heading(p.course, p.lat, p.lon) };
  }
  state.vias = g.vias.map((p) => v.toPlane(p.lat, p.lon));
  const plane = (ring) => ring.map((p) => { const q = v.toPlane(p.lat, p.lon); return [q.x, q.y]; });
  state.obstacles = g.obstacles.map(plane);
  state.keepIn = g.keepIn ? plane(g.keepIn) : null;
}

/** The plane's obstacles and keep-in boundary (edited by the user) back to latitude and longitude. */
function geoMapFromPlane() {
  if (state.frame !== "wgs84") return;
  const v = state.geoView;
  const geo = (ring) => ring.map(([x, y]) => { const at = v.toLatLon(x, y); return { lat: round(at.lat, 7), lon: round(at.lon, 7) }; });
  state.geo.obstacles = state.obstacles.map(geo);
  state.geo.keepIn = state.keepIn ? geo(state.keepIn) : null;
}

/** The plane pose of `name` (moved or turned by the user) back to latitude, longitude and course. */
function geoFromPlane(name) {
  const v = state.geoView, p = state[name], at = v.toLatLon(p.x, p.y);
  state.geo[name] = { lat: round(at.lat, 7), lon: round(at.lon, 7), course: round(v.course(p.heading, at.lat, at.lon), 4) };
}

function geoViasFromPlane() {
  const v = state.geoView;
  state.geo.vias = state.vias.map((p) => { const at = v.toLatLon(p.x, p.y); return { lat: round(at.lat, 7), lon: round(at.lon, 7) }; });
}

/** Tick labels of the plane in latitude (on the central meridian) and longitude (on the latitude of origin). */
function geoLabels() {
  const v = state.geoView;
  const mPerDeg = (Math.PI / 180) * v.R;
  return {
    x: (x, step) => v.toLatLon(x, 0).lon.toFixed(degreeDigits(step / (mPerDeg * Math.cos(v.phi0)))),
    y: (y, step) => v.toLatLon(0, y).lat.toFixed(degreeDigits(step / mPerDeg)),
    xTitle: "longitude (°E) at the latitude of origin",
    yTitle: "latitude (°N)",
    note: "transverse Mercator plane of the mission",
  };
}

function setFrame(frame) {
  if (frame === state.frame) return;
  state.frame = frame;
  state.raw = {};
  state.answer = null; state.planned = null; state.dubins = null;
  if (frame === "wgs84") {
    if (!state.geoTouched) { // limits that suit a mission of hundreds of metres, the first time
      $("kmax").value = String(GEO_DEFAULTS.limits.kmax);
      $("rate").value = String(GEO_DEFAULTS.limits.rate);
      $("kmax").dispatchEvent(new Event("input")); $("rate").dispatchEvent(new Event("input"));
      state.geoTouched = true;
    }
    state.localMap = { obstacles: state.obstacles, keepIn: state.keepIn }; // kept for the way back
    placeGeo();
  } else {
    state.start = { ...DEFAULTS.start }; state.goal = { ...DEFAULTS.goal }; state.vias = [];
    const kept = state.localMap || { obstacles: [], keepIn: null };
    state.obstacles = kept.obstacles; state.keepIn = kept.keepIn; state.localMap = null;
  }
  const geo = frame === "wgs84";
  $("col-x").innerHTML = geo ? "lat <em>°</em>" : "x <em>m</em>";
  $("col-y").innerHTML = geo ? "lon <em>°</em>" : "y <em>m</em>";
  $("col-h").innerHTML = geo ? "course <em>°</em>" : "heading <em>°</em>";
  for (const name of ["start", "goal"]) {
    $(`${name}-x`).setAttribute("aria-label", `${name} ${geo ? "latitude" : "x"}`);
    $(`${name}-y`).setAttribute("aria-label", `${name} ${geo ? "longitude" : "y"}`);
    $(`${name}-h`).setAttribute("aria-label", `${name} ${geo ? "course (degrees clockwise from north)" : "heading (degrees)"}`);
  }
  document.body.classList.toggle("geographic", geo);
  state.fitPending = true;
  syncPoseFields(); renderPlane(); schedulePlan(0);
}

// ---------------------------------------------------------------------- fetch --

const RETRIES = 3; // of a 503 with Retry-After (busy, not ready yet), after the time it asks for
const KEY_STORE = "smoothpath-api-key"; // sessionStorage: the API key, for this tab only

/** The API key the user gave (sessionStorage), or "" (a server without keys needs none). */
function apiKey() {
  try {
    return sessionStorage.getItem(KEY_STORE) || "";
  } catch (error) {
    return $("api-key").value.trim(); // storage refused (private mode): the field itself
  }
}

/** Request headers: JSON, and the API key when there is one. */
function headers(accept = "application/json") {
  const h = { "Content-Type": "application/json", Accept: accept };
  const key = apiKey();
  if (key) h["X-API-Key"] = key;
  return h;
}

/** A 401: open the API-key field so the user can give (or correct) the key. */
function askForKey(result) {
  if (result.code !== "unauthorized") return;
  const box = $("api-key-box");
  box.hidden = false;
  box.open = true;
  $("api-key-hint").textContent = apiKey() ? "the service refused this key" : "this service needs an API key";
}

/** POST `body` to `url`; resolves {ok, data} or {ok: false, code, message} (never rejects). */
async function post(url, body, retries = RETRIES) {
  let response;
  try {
    response = await fetch(url, { method: "POST", headers: headers(), body: JSON.stringify(body) });
  } catch (error) {
    return { ok: false, code: "network_error", message: `cannot reach the service (${error.message})` };
  }
  const retryAfter = Number(response.headers.get("Retry-After"));
  if (response.status === 503 && retries > 0 && retryAfter > 0 && retryAfter <= 10) {
    await new Promise((resolve) => setTimeout(resolve, retryAfter * 1000));
    return post(url, body, retries - 1);
  }
  let data = null;
  try {
    data = await response.json();
  } catch (error) {
    data = null; // not JSON: reported below with the status
  }
  if (response.ok && data) return { ok: true, data };
  if (response.status === 401) {
    const result = { ok: false, code: "unauthorized", message: (data && data.message) || "missing or invalid API key" };
    askForKey(result);
    return result;
  }
  if (data && typeof data.message === "string") return { ok: false, code: data.code || `http_${response.status}`, message: data.message };
  return { ok: false, code: `http_${response.status}`, message: `the service answered ${response.status} ${response.statusText}` };
}

/**
 * Run `task` (async) so that at most one runs at a time: a call while one runs
 * asks for one more run after it, with the state of that moment. A drag thus
 * never queues stale work on the service, and each answer shown is newer than
 * the one before.
 */
function coalesced(task, onIdle) {
  let running = false, again = false;
  const run = async () => {
    if (running) { again = true; return; }
    running = true;
    try {
      await task();
    } finally {
      running = false;
    }
    if (again) { again = false; run(); } else onIdle();
  };
  return run;
}

/** A debounced, coalesced job; `box` gets aria-busy while a run is due or running. */
function job(task, box) {
  let timer = 0;
  const run = coalesced(task, () => { if (!timer) box.setAttribute("aria-busy", "false"); });
  return (delay) => {
    clearTimeout(timer);
    box.setAttribute("aria-busy", "true");
    timer = setTimeout(() => { timer = 0; run(); }, delay);
  };
}

function schedulePlan(delay = PLAN_DELAY_MS) {
  setStatus("planning…", true);
  planJob(delay);
}

const planJob = job(async () => {
  const body = planBody();
  const t0 = performance.now();
  const result = await post("plan", body);
  if (!result.ok) {
    showError($("error"), result);
    document.body.classList.add("stale");
    setStatus("the service refused the request");
    render();
    return;
  }
  hideError($("error"));
  document.body.classList.remove("stale");
  state.answer = result.data;
  state.planned = body;
  state.roundTripMs = performance.now() - t0;
  if (result.data.frame && state.frame === "wgs84" && !state.drag) placeGeo(result.data.frame.centre);
  state.dubins = referenceOf(body, result.data);
  state.hover = null;
  setStatus(`planned in ${fmt(result.data.solve_time_ms, 3)} ms (round trip ${fmt(state.roundTripMs, 3)} ms)`);
  render();
}, $("plane-box"));

/** The Dubins reference of an answer: the service's word (two poses) or via headings (routes); a
 * geographic answer's in the plane it states. */
function referenceOf(body, answer) {
  const k = answer.parameters.max_curvature;
  const planar = answer.frame || body;
  const vias = planar.waypoints || [];
  return dubinsReference(planar.start, vias, planar.goal, k, answer.dubins.waypoint_headings, answer.dubins.word || null);
}

function showError(box, result) {
  box.hidden = false;
  if (box.id === "error") {
    $("error-code").textContent = result.code;
    $("error-message").textContent = result.message;
  } else {
    box.textContent = `${result.code}: ${result.message}`;
  }
}

function hideError(box) {
  box.hidden = true;
}

function setStatus(message, busy = false) {
  const node = $("status");
  node.textContent = message;
  node.classList.toggle("busy", busy);
}

// --------------------------------------------------------------------- drawing --

function contentBox() {
  const pts = [[state.start.x, state.start.y], [state.goal.x, state.goal.y], ...state.vias.map((v) => [v.x, v.y])];
  const samples = state.answer && state.answer.samples;
  if (samples) for (let i = 0; i < samples.x.length; i++) pts.push([samples.x[i], samples.y[i]]);
  if (state.dubins) pts.push(...state.dubins.points);
  for (const ring of state.obstacles) pts.push(...ring);
  if (state.keepIn) pts.push(...state.keepIn);
  return bbox(pts);
}

function sizeSvg(svg, v) {
  const width = Math.max(320, Math.round(svg.getBoundingClientRect().width || 800));
  const height = Math.round(svg.getBoundingClientRect().height || v.height);
  v.resize(width, height);
  svg.setAttribute("viewBox", `0 0 ${width} ${height}`);
}

function renderPlane() {
  const svg = $("plane");
  sizeSvg(svg, view);
  const box = contentBox();
  if (!state.drag && box) {
    const w = view.world();
    const small = (box.x1 - box.x0) < 0.3 * (w.x1 - w.x0) && (box.y1 - box.y0) < 0.3 * (w.y1 - w.y0);
    if (state.fitPending || !view.contains(box) || small) view.fit(box, 0.1);
    state.fitPending = false;
  }
  clear(svg);
  drawGrid(svg, view, "plane-clip", state.frame === "wgs84" && state.geoView ? geoLabels() : null);
  const layer = el("g", { "clip-path": "url(#plane-clip)" }, svg);
  const p = view.plot;
  el("rect", { x: p.left, y: p.top, width: p.width, height: p.height, fill: "transparent", "data-handle": "plane" }, layer);
  const ringData = (ring) => pathData(ring, view) + "Z";
  if (state.keepIn) {
    el("path", { id: "keep-in", class: "keep-in", d: ringData(state.keepIn) }, layer);
  }
  state.obstacles.forEach((ring, i) => {
    el("path", { class: "obstacle", id: `obstacle-${i}`, d: ringData(ring), "data-handle": `obstacle-${i}` }, layer);
  });
  const avoid = state.answer && state.answer.avoidance;
  if (state.dubins && !(avoid && avoid.method === "route")) {
    el("path", { id: "dubins-path", class: "dubins", d: pathData(state.dubins.points, view),
      "data-length": state.dubins.length, "data-word": state.dubins.word, "data-points": state.dubins.points.length }, layer);
  }
  const answer = state.answer;
  if (answer) {
    const { x, y } = answer.samples;
    const pts = x.map((xi, i) => [xi, y[i]]);
    el("path", { id: "smooth-path", class: "smooth", d: pathData(pts, view), "data-points": pts.length,
      "data-length": answer.length, "data-word": answer.word }, layer);
    if (state.hover !== null && state.hover < x.length) {
      el("circle", { class: "hover-marker", cx: view.sx(x[state.hover]), cy: view.sy(y[state.hover]), r: 6 }, layer);
    }
    const ch = answer.checks;
    if (ch.min_clearance_s !== null && ch.min_clearance_s !== undefined) {
      const i = nearestIndex(answer.samples.s, ch.min_clearance_s);
      const r = Math.max(4, Math.min(60, ch.min_clearance * view.scale));
      el("circle", { id: "clearance-mark", class: "clearance-mark", cx: view.sx(x[i]), cy: view.sy(y[i]), r,
        "data-clearance": ch.min_clearance }, layer);
    }
    if (avoid) {
      for (const [vx, vy] of avoid.via_points) {
        el("circle", { class: "added-via", cx: view.sx(vx), cy: view.sy(vy), r: 3.5 }, layer);
      }
    }
  }
  // corner handles of the obstacles and the keep-in boundary, above the paths
  state.obstacles.forEach((ring, i) => ring.forEach((c, j) => {
    el("circle", { class: "vertex", cx: view.sx(c[0]), cy: view.sy(c[1]), r: 5, "data-handle": `corner-${i}.${j}` }, layer);
  }));
  if (state.keepIn) {
    state.keepIn.forEach((c, j) => {
      el("circle", { class: "keep-in-vertex", cx: view.sx(c[0]), cy: view.sy(c[1]), r: 5, "data-handle": `keepin-${j}` }, layer);
    });
  }
  state.vias.forEach((v, i) => {
    const g = el("g", { class: "via-point" }, layer);
    el("circle", { class: "via", cx: view.sx(v.x), cy: view.sy(v.y), r: 7, "data-handle": `via-${i}` }, g);
    text(g, view.sx(v.x) + 9, view.sy(v.y) - 8, String(i + 1), { class: "via-label" });
  });
  for (const name of ["start", "goal"]) {
    const { body, knob } = drawPose(layer, view, state[name], name, name);
    body.setAttribute("data-handle", `${name}-move`);
    knob.setAttribute("data-handle", `${name}-rotate`);
    body.id = `${name}-handle`;
    knob.id = `${name}-heading-handle`;
  }
}

function renderCharts() {
  const answer = state.answer;
  if (!answer) return;
  const s = answer.samples.s, par = answer.parameters, lim = state.planned.limits;
  const marks = state.planned.waypoints ? answer.waypoint_s : [];
  const implied = (key) => (key in lim ? "" : " (no limit set: the transition's)");
  // a ramp without an acceleration limit is the clothoid: d²κ/ds² is an impulse at its joints
  const accelLabel = par.max_curvature_accel === null
    ? "unbounded: clothoid joints (an impulse there, 0 between)"
    : `±${fmt(par.max_curvature_accel)} 1/m³${implied("max_curvature_accel")}`;
  const charts = [
    ["chart-k", answer.samples.curvature, par.max_curvature, `±${fmt(par.max_curvature)} 1/m`, "curvature κ (1/m)", "curvature", "1/m"],
    ["chart-rate", answer.samples.curvature_rate, par.max_curvature_rate,
      `±${fmt(par.max_curvature_rate)} 1/m²${implied("max_curvature_rate")}`, "curvature rate dκ/ds (1/m²)", "curvature rate", "1/m²"],
    ["chart-accel", answer.samples.curvature_accel, par.max_curvature_accel,
      accelLabel, "curvature acceleration d²κ/ds² (1/m³)", "curvature accel.", "1/m³"],
  ];
  charts.forEach(([id, v, limit, limitLabel, title, name, unit], index) => {
    const svg = $(id);
    const width = Math.max(320, Math.round(svg.getBoundingClientRect().width || 800));
    const key = ["max_curvature", "max_curvature_rate", "max_curvature_accel"][index];
    const chart = drawChart(svg, width, index === 2 ? 150 : 132,
      { s, v, limit, limitLabel, title, marks, xTitle: index === 2 ? "s (m)" : "", implied: !(key in lim) });
    if (state.hover !== null && state.hover < s.length) {
      const i = state.hover;
      chart.cursor.setAttribute("x1", chart.X(s[i])); chart.cursor.setAttribute("x2", chart.X(s[i]));
      chart.cursor.setAttribute("visibility", "visible");
      chart.readout.textContent = `s = ${fmt(s[i])} m   ${name} = ${fmt(v[i])} ${unit}`;
    }
    svg.onpointermove = (event) => {
      const rect = svg.getBoundingClientRect();
      const target = chart.toS(((event.clientX - rect.left) * width) / rect.width);
      state.hover = nearestIndex(s, target);
      renderPlane(); renderCharts();
    };
    svg.onpointerleave = () => { state.hover = null; renderPlane(); renderCharts(); };
  });
}

function nearestIndex(sorted, target) {
  let lo = 0, hi = sorted.length - 1;
  while (hi - lo > 1) {
    const mid = (lo + hi) >> 1;
    if (sorted[mid] < target) lo = mid; else hi = mid;
  }
  return Math.abs(sorted[hi] - target) < Math.abs(sorted[lo] - target) ? hi : lo;
}

function row(tbody, label, value, cls = "") {
  const tr = document.createElement("tr");
  const th = document.createElement("th"); th.textContent = label;
  const td = document.createElement("td"); td.textContent = value;
  if (cls) td.className = cls;
  tr.append(th, td);
  tbody.appendChild(tr);
  return td;
}

function renderNumbers() {
  const tbody = $("numbers").tBodies[0];
  tbody.replaceChildren();
  const a = state.answer;
  if (!a) return;
  const par = a.parameters, ch = a.checks;
  const ratio = a.dubins.length > 0 ? a.length / a.dubins.length : 1;
  const dubinsWord = a.dubins.word || (state.dubins ? state.dubins.word : "");
  row(tbody, "word", a.word).id = "num-word";
  row(tbody, "length", `${fmt(a.length, 6)} m`).id = "num-length";
  row(tbody, "Dubins", `${dubinsWord} ${fmt(a.dubins.length, 6)} m`).id = "num-dubins";
  row(tbody, "length / Dubins", fmt(ratio, 5)).id = "num-ratio";
  row(tbody, "transitions", par.family === "ramp" ? `ramp, r = ${fmt(par.ramp_length, 4)} m` : "bump").id = "num-family";
  row(tbody, "shape c", `${fmt(par.c, 4)}${state.planned.shape.c === "auto" ? " (auto)" : ""}`);
  row(tbody, "transition", `${fmt(par.transition_length, 4)} m`);
  // Against the limits asked for; a limit left open shows what the full transition implies, uncoloured.
  const lim = state.planned.limits;
  const maxima = [
    ["max |κ|", ch.max_abs_curvature, par.max_curvature, "1/m", "max_curvature"],
    ["max |dκ/ds|", ch.max_abs_curvature_rate, par.max_curvature_rate, "1/m²", "max_curvature_rate"],
    ["max |d²κ/ds²|", ch.max_abs_curvature_accel, par.max_curvature_accel, "1/m³", "max_curvature_accel"],
  ];
  for (const [label, value, limit, unit, key] of maxima) {
    if (value === null) { // unbounded (the clothoid limit of the ramp)
      row(tbody, label, "unbounded (clothoid joints)", key in lim ? "bad" : "").id = "num-accel";
      continue;
    }
    const asked = key in lim;
    const cls = !asked ? "" : value <= limit * (1 + 1e-9) ? "ok" : "bad";
    row(tbody, label, asked ? `${fmt(value)} / ${fmt(limit)} ${unit}` : `${fmt(value)} ${unit} (no limit)`, cls);
  }
  row(tbody, "within limits", ch.within_limits ? "yes" : "NO", ch.within_limits ? "ok" : "bad").id = "num-within";
  row(tbody, "end error", `${fmt(ch.end_position_error, 2)} m, ${fmt(ch.end_heading_error, 2)} rad`).id = "num-end-error";
  if (ch.waypoint_errors.length) row(tbody, "via errors", `max ${fmt(Math.max(...ch.waypoint_errors), 2)} m`);
  if (ch.min_clearance !== null && ch.min_clearance !== undefined) {
    const asked = a.avoidance.clearance;
    const ok = ch.min_clearance >= asked;
    row(tbody, "min clearance", `${fmt(ch.min_clearance, 4)} m ≥ ${fmt(asked, 4)} m (${a.avoidance.method}` +
      `${a.avoidance.nearest ? `, nearest ${a.avoidance.nearest}` : ""})`, ok ? "ok" : "bad").id = "num-clearance";
  }
  row(tbody, "turns", a.turns.map((t) => `${t.direction} ${fmt(t.angle / DEG, 4)}° ${t.kind}`).join(", ") || "none");
  row(tbody, "guidance", `${fmt(a.guidance.speed, 4)} m/s, ${fmt(a.guidance.duration, 4)} s`);
  row(tbody, "solve time", `${fmt(a.solve_time_ms, 3)} ms`).id = "num-solve-time";
  if (a.frame) {
    const f = a.frame;
    row(tbody, "frame", `WGS 84 in a transverse Mercator plane centred at ${f.centre.lat}°, ${f.centre.lon}°`).id = "num-frame";
    row(tbody, "scale error", `≤ ${fmt(f.scale_error_bound, 3)} (half-width ${fmt(f.half_width, 5)} m of ${fmt(f.max_half_width, 5)} m)`).id = "num-scale";
    const n = a.samples.lat.length - 1;
    row(tbody, "end", `${a.samples.lat[n].toFixed(7)}°, ${a.samples.lon[n].toFixed(7)}°, course ${fmt(a.samples.course[n], 6)}°`).id = "num-geo-end";
  }
}

function syncPoseFields() {
  if (state.frame === "wgs84") return syncGeoFields();
  for (const name of ["start", "goal"]) {
    const pose = state[name];
    for (const [key, id, value] of [["x", "x", pose.x], ["y", "y", pose.y], ["heading", "h", pose.heading / DEG]]) {
      const input = $(`${name}-${id}`);
      if (document.activeElement === input || `${name}.${key}` in state.raw) continue;
      input.value = String(Number(value.toFixed(key === "heading" ? 2 : 3)));
    }
  }
  syncViaCount();
}

function syncGeoFields() {
  for (const name of ["start", "goal"]) {
    const pose = state.geo[name];
    for (const [key, id, value, digits] of [["x", "x", pose.lat, 7], ["y", "y", pose.lon, 7], ["heading", "h", pose.course, 2]]) {
      const input = $(`${name}-${id}`);
      if (document.activeElement === input || `${name}.${key}` in state.raw) continue;
      input.value = String(Number(value.toFixed(digits)));
    }
  }
  syncViaCount();
}

function syncViaCount() {
  const n = state.vias.length;
  $("via-count").textContent = n ? `${n} via point${n > 1 ? "s" : ""}` : "no via points";
  $("clear-vias").disabled = n === 0;
  const m = state.obstacles.length;
  $("obstacle-count").textContent = (m ? `${m} obstacle${m > 1 ? "s" : ""}` : "no obstacles") +
    (state.keepIn ? ", keep-in boundary" : "");
  $("clear-obstacles").disabled = m === 0;
  $("keep-in-on").checked = state.keepIn !== null;
}

function render() {
  renderPlane();
  renderCharts();
  renderNumbers();
  syncPoseFields();
}

// ------------------------------------------------------------------ turn family --

function scheduleFamily(delay = FAMILY_DELAY_MS) {
  familyJob(delay);
}

const familyJob = job(async () => {
  const limits = limitsBody(), shape = shapeBody();
  const count = typed($("family-count").value);
  const result = await post("profile", { limits, shape, family: { count }, sampling: { count: 2 } });
  if (!result.ok) {
    showError($("family-error"), result);
    return;
  }
  const family = result.data.family;
  const pick = (branch) => {
    const n = branch.angle.length, m = Math.min(FAMILY_PATHS, n);
    return Array.from({ length: m }, (_, j) => branch.angle[Math.round(((j + 1) * n) / m) - 1]);
  };
  const angles = [...pick(family.small).map((a) => ["small", a]), ...pick(family.large).map((a) => ["large", a])];
  const turns = await Promise.all(angles.map(([, angle]) =>
    post("profile", { limits, shape, kind: "turn", turn_angle: angle, sampling: { count: 120 } })));
  const failed = turns.find((t) => !t.ok);
  if (failed) {
    showError($("family-error"), failed);
    return;
  }
  hideError($("family-error"));
  state.family = {
    data: result.data,
    paths: turns.map((t, i) => ({ branch: angles[i][0], samples: t.data.samples })),
    limits,
  };
  renderFamily();
}, $("family-box"));

function renderFamily() {
  const svg = $("family");
  const fam = state.family;
  sizeSvg(svg, familyView);
  clear(svg);
  if (!fam) return;
  const { small, large } = fam.data.family;
  const k = fam.limits.max_curvature;
  const R = 1 / k;
  const pts = [[0, 0], [-R, 0], [R, 2 * R]];
  for (const b of [small, large]) for (let i = 0; i < b.x.length; i++) pts.push([b.x[i], b.y[i]]);
  for (const p of fam.paths) for (let i = 0; i < p.samples.x.length; i++) pts.push([p.samples.x[i], p.samples.y[i]]);
  familyView.fit(bbox(pts), 0.08, 0);
  drawGrid(svg, familyView, "family-clip");
  const layer = el("g", { "clip-path": "url(#family-clip)" }, svg);
  el("circle", { class: "dubins-circle", cx: familyView.sx(0), cy: familyView.sy(R), r: R * familyView.scale }, layer);
  for (const p of fam.paths) {
    const line = p.samples.x.map((x, i) => [x, p.samples.y[i]]);
    el("path", { class: `turn-path ${p.branch}`, d: pathData(line, familyView) }, layer);
  }
  for (const [name, b] of [["small", small], ["large", large]]) {
    const g = el("g", { class: `end-poses ${name}`, "data-count": b.x.length }, layer);
    for (let i = 0; i < b.x.length; i++) {
      const x = familyView.sx(b.x[i]), y = familyView.sy(b.y[i]);
      const ux = Math.cos(b.heading[i]), uy = -Math.sin(b.heading[i]);
      const pose = el("g", { class: `end-pose ${name}` }, g);
      el("line", { x1: x, y1: y, x2: x + 16 * ux, y2: y + 16 * uy }, pose);
      el("circle", { cx: x, cy: y, r: 3 }, pose);
    }
  }
  el("circle", { class: "origin", cx: familyView.sx(0), cy: familyView.sy(0), r: 4 }, layer);
  const boundary = small.angle[small.angle.length - 1];
  const p = fam.data.parameters;
  $("family-info").textContent =
    `— largest small turn ${fmt(boundary / DEG, 4)}°, transition ${fmt(p.transition_length, 4)} m, c = ${fmt(p.c, 4)}`;
}

// ------------------------------------------------------------------ interaction --

function pointerWorld(event, svg) {
  const rect = svg.getBoundingClientRect();
  const px = ((event.clientX - rect.left) * view.width) / rect.width;
  const py = ((event.clientY - rect.top) * view.height) / rect.height;
  return { x: view.wx(px), y: view.wy(py), px, py };
}

/** Index at which a new via point adds the least length to start -> vias -> goal. */
function insertionIndex(point) {
  const nodes = [state.start, ...state.vias, state.goal];
  let best = 0, bestCost = Infinity;
  for (let i = 0; i + 1 < nodes.length; i++) {
    const a = nodes[i], b = nodes[i + 1];
    const cost = Math.hypot(point.x - a.x, point.y - a.y) + Math.hypot(b.x - point.x, b.y - point.y) - Math.hypot(b.x - a.x, b.y - a.y);
    if (cost < bestCost) { bestCost = cost; best = i; }
  }
  return best;
}

function round(value, digits = 3) {
  return Number(value.toFixed(digits));
}

function installPlaneInteraction() {
  const svg = $("plane");
  svg.addEventListener("pointerdown", (event) => {
    const handle = event.target.closest("[data-handle]");
    if (!handle || event.button !== 0) return;
    const at = pointerWorld(event, svg);
    state.drag = { handle: handle.getAttribute("data-handle"), x: at.px, y: at.py, moved: false };
    svg.setPointerCapture(event.pointerId);
    event.preventDefault();
  });
  svg.addEventListener("pointermove", (event) => {
    const drag = state.drag;
    if (!drag) return;
    const at = pointerWorld(event, svg);
    if (!drag.moved && Math.hypot(at.px - drag.x, at.py - drag.y) < 4) return;
    drag.moved = true;
    const [what, action] = drag.handle.split("-");
    if (what === "start" || what === "goal") {
      const pose = state[what];
      if (action === "move") {
        pose.x = round(at.x); pose.y = round(at.y);
        delete state.raw[`${what}.x`]; delete state.raw[`${what}.y`];
      } else {
        let heading = Math.atan2(at.y - pose.y, at.x - pose.x);
        if (event.shiftKey) heading = Math.round(heading / (15 * DEG)) * 15 * DEG;
        pose.heading = round(heading, 5);
        delete state.raw[`${what}.heading`];
      }
      if (state.frame === "wgs84") geoFromPlane(what);
    } else if (what === "via") {
      state.vias[Number(action)] = { x: round(at.x), y: round(at.y) };
      if (state.frame === "wgs84") geoViasFromPlane();
    } else if (what === "obstacle") {
      // move the whole polygon with the pointer (from where the drag started)
      const start = drag.origin || (drag.origin = { at: { x: view.wx(drag.x), y: view.wy(drag.y) },
        ring: state.obstacles[Number(action)].map((c) => [...c]) });
      const dx = at.x - start.at.x, dy = at.y - start.at.y;
      state.obstacles[Number(action)] = start.ring.map((c) => [round(c[0] + dx), round(c[1] + dy)]);
      geoMapFromPlane();
    } else if (what === "corner") {
      const [i, j] = action.split(".").map(Number);
      state.obstacles[i][j] = [round(at.x), round(at.y)];
      geoMapFromPlane();
    } else if (what === "keepin") {
      state.keepIn[Number(action)] = [round(at.x), round(at.y)];
      geoMapFromPlane();
    } else {
      return; // the background: a click adds a via point on release
    }
    renderPlane(); syncPoseFields();
    schedulePlan(DRAG_DELAY_MS);
  });
  const release = (event) => {
    const drag = state.drag;
    if (!drag) return;
    state.drag = null;
    if (svg.hasPointerCapture(event.pointerId)) svg.releasePointerCapture(event.pointerId);
    if (event.type === "pointercancel") return;
    const [what, action] = drag.handle.split("-");
    if (!drag.moved && what === "plane") {
      const at = pointerWorld(event, svg);
      const point = { x: round(at.x), y: round(at.y) };
      state.vias.splice(insertionIndex(point), 0, point);
      if (state.frame === "wgs84") geoViasFromPlane();
      renderPlane(); syncPoseFields(); schedulePlan(0);
    } else if (!drag.moved && what === "via") {
      state.vias.splice(Number(action), 1);
      if (state.frame === "wgs84") geoViasFromPlane();
      renderPlane(); syncPoseFields(); schedulePlan(0);
    } else if (!drag.moved && what === "obstacle") {
      state.obstacles.splice(Number(action), 1); // a click on an obstacle deletes it
      geoMapFromPlane();
      renderPlane(); syncPoseFields(); schedulePlan(0);
    } else if (drag.moved) {
      renderPlane(); // refit if the drag left the view
    }
  };
  svg.addEventListener("pointerup", release);
  svg.addEventListener("pointercancel", release);
}

function sliderToValue(key, t) {
  const { lo, hi } = SLIDERS[key];
  return lo * Math.pow(hi / lo, t / 1000);
}

function valueToSlider(key, value) {
  const { lo, hi } = SLIDERS[key];
  return Math.round((1000 * Math.log(value / lo)) / Math.log(hi / lo));
}

function installControls() {
  const limitsChanged = () => { schedulePlan(); scheduleFamily(); };
  const keyField = $("api-key");
  keyField.value = apiKey();
  if (keyField.value) $("api-key-box").hidden = false;
  keyField.addEventListener("change", () => {
    try {
      if (keyField.value.trim()) sessionStorage.setItem(KEY_STORE, keyField.value.trim());
      else sessionStorage.removeItem(KEY_STORE);
    } catch (error) { /* storage refused: apiKey() reads the field */ }
    $("api-key-hint").textContent = "";
    schedulePlan(0); scheduleFamily(0);
  });
  for (const key of Object.keys(SLIDERS)) {
    const input = $(key), slider = $(`${key}-range`);
    const onChange = key === "speed" ? () => schedulePlan() : limitsChanged;
    const syncSlider = () => {
      const value = Number(input.value);
      if (Number.isFinite(value) && value > 0) slider.value = valueToSlider(key, value);
    };
    syncSlider();
    input.addEventListener("input", () => { syncSlider(); onChange(); });
    slider.addEventListener("input", () => {
      input.value = String(Number(sliderToValue(key, Number(slider.value)).toPrecision(3)));
      onChange();
    });
  }
  $("shape-family").addEventListener("change", limitsChanged);
  const c = $("c"), cRange = $("c-range"), cAuto = $("c-auto");
  cRange.value = c.value;
  c.addEventListener("input", () => { if (Number.isFinite(Number(c.value))) cRange.value = c.value; limitsChanged(); });
  cRange.addEventListener("input", () => { c.value = cRange.value; limitsChanged(); });
  for (const [box, ids] of [[$("rate-on"), ["rate", "rate-range"]], [$("accel-on"), ["accel", "accel-range"]],
    [cAuto, ["c", "c-range"]]]) {
    const apply = () => ids.forEach((id) => { $(id).disabled = box === cAuto ? box.checked : !box.checked; });
    apply();
    box.addEventListener("change", () => { apply(); limitsChanged(); });
  }
  for (const name of ["start", "goal"]) {
    for (const [key, id] of [["x", "x"], ["y", "y"], ["heading", "h"]]) {
      const input = $(`${name}-${id}`);
      input.addEventListener("input", () => {
        const value = typed(input.value);
        if (typeof value === "number" && state.frame === "wgs84") {
          state.geo[name][{ x: "lat", y: "lon", heading: "course" }[key]] = value;
          delete state.raw[`${name}.${key}`];
          placeGeo();
        } else if (typeof value === "number") {
          state[name][key] = key === "heading" ? value * DEG : value;
          delete state.raw[`${name}.${key}`];
        } else {
          state.raw[`${name}.${key}`] = value;
        }
        renderPlane();
        schedulePlan();
      });
      input.addEventListener("change", () => syncPoseFields());
    }
  }
  $("family-count").addEventListener("input", () => scheduleFamily());
  $("clear-vias").addEventListener("click", () => {
    state.vias = []; state.geo.vias = []; renderPlane(); syncPoseFields(); schedulePlan(0);
  });
  $("frame").addEventListener("change", () => setFrame($("frame").value));
  $("fit").addEventListener("click", () => { state.fitPending = true; renderPlane(); });
  $("add-obstacle").addEventListener("click", () => {
    // a square between start and goal (or at the view's centre), a fifth of the view wide
    const w = view.world();
    const size = round(0.12 * Math.min(w.x1 - w.x0, w.y1 - w.y0), 2);
    const cx = round(0.5 * (state.start.x + state.goal.x)), cy = round(0.5 * (state.start.y + state.goal.y));
    const h = size / 2;
    state.obstacles.push([[cx - h, cy - h], [cx + h, cy - h], [cx + h, cy + h], [cx - h, cy + h]].map(
      (c) => [round(c[0]), round(c[1])]));
    geoMapFromPlane();
    renderPlane(); syncPoseFields(); schedulePlan(0);
  });
  $("keep-in-on").addEventListener("change", () => {
    if ($("keep-in-on").checked) {
      const pts = [[state.start.x, state.start.y], [state.goal.x, state.goal.y], ...state.vias.map((v) => [v.x, v.y]),
        ...state.obstacles.flat()];
      const b = bbox(pts), pad = 4 / Math.max(Number($("kmax").value) || 1, 1e-3);
      state.keepIn = [[b.x0 - pad, b.y0 - pad], [b.x1 + pad, b.y0 - pad], [b.x1 + pad, b.y1 + pad], [b.x0 - pad, b.y1 + pad]]
        .map((c) => [round(c[0]), round(c[1])]);
    } else {
      state.keepIn = null;
    }
    geoMapFromPlane();
    renderPlane(); syncPoseFields(); schedulePlan(0);
  });
  $("clear-obstacles").addEventListener("click", () => {
    state.obstacles = []; geoMapFromPlane(); renderPlane(); syncPoseFields(); schedulePlan(0);
  });
  $("clearance").addEventListener("input", () => { if (state.obstacles.length || state.keepIn) schedulePlan(); });
  $("reset").addEventListener("click", () => {
    state.start = { ...DEFAULTS.start }; state.goal = { ...DEFAULTS.goal }; state.vias = []; state.raw = {};
    state.geo = { start: { ...GEO_DEFAULTS.start }, goal: { ...GEO_DEFAULTS.goal }, vias: [], obstacles: [], keepIn: null };
    state.obstacles = []; state.keepIn = null;
    if (state.frame === "wgs84") placeGeo();
    state.fitPending = true;
    syncPoseFields(); renderPlane(); schedulePlan(0);
  });
  const download = (link, format, accept, filename) => link.addEventListener("click", async (event) => {
    event.preventDefault();
    const response = await fetch(`plan?format=${format}`, {
      method: "POST", headers: headers(accept), body: JSON.stringify(planBody()),
    }).catch((error) => ({ ok: false, statusText: error.message, json: async () => null }));
    if (!response.ok) {
      const data = await response.json().catch(() => null);
      const result = data && data.message ? data : { code: format, message: response.statusText };
      if (response.status === 401) askForKey({ code: "unauthorized" });
      showError($("error"), result);
      return;
    }
    const url = URL.createObjectURL(await response.blob());
    const a = document.createElement("a");
    a.href = url; a.download = filename;
    document.body.appendChild(a); a.click(); a.remove();
    setTimeout(() => URL.revokeObjectURL(url), 1000);
  });
  download($("svg-link"), "svg", "image/svg+xml", "smoothpath-plan.svg");
  download($("geojson-link"), "geojson", "application/geo+json", "smoothpath-plan.geojson");
  let resizeTimer = 0;
  window.addEventListener("resize", () => {
    clearTimeout(resizeTimer);
    resizeTimer = setTimeout(() => { state.fitPending = true; render(); renderFamily(); }, 100);
  });
}

function start() {
  installControls();
  installPlaneInteraction();
  syncPoseFields();
  renderPlane();
  schedulePlan(0);
  scheduleFamily(0);
}

start();
