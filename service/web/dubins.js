// Classic Dubins paths (the discontinuous-curvature reference), closed forms.
// A port of core/dubins.py (Shkel & Lumelsky's normalised frame, as in OMPL):
// poses are {x, y, heading} in m, m, rad; k is the curvature bound (1/m), so
// the turning radius is 1/k. Used by the planner page to draw the dashed
// Dubins reference beside the smooth path; /plan only returns its word and length.

export const WORDS = ["LSL", "RSR", "LSR", "RSL", "RLR", "LRL"];

const TWO_PI = 2 * Math.PI;
const ANGLE_SNAP_TOL = 1e-10;
const TANGENT_TOL = 1e-12;
const COINCIDENT_TOL = 1e-20;
const CCC_TOL = 1e-12;
const TIE_REL_TOL = 1e-12;
const SIGN = { L: 1, R: -1, S: 0 };

function mod2pi(x) {
  let r = x % TWO_PI;
  if (r < 0) r += TWO_PI;
  return TWO_PI - r < ANGLE_SNAP_TOL ? 0 : r;
}

export function wrap(x) {
  let r = (x + Math.PI) % TWO_PI;
  if (r < 0) r += TWO_PI;
  return r - Math.PI;
}

function normalise(start, goal, k) {
  const dx = goal.x - start.x, dy = goal.y - start.y;
  const dist = Math.hypot(dx, dy);
  const phi = dist === 0 ? start.heading : Math.atan2(dy, dx);
  return [mod2pi(start.heading - phi), mod2pi(goal.heading - phi), dist * k];
}

function centres(a, b, d, side) {
  const sa = side * Math.sin(a), ca = Math.cos(a), sb = side * Math.sin(b), cb = Math.cos(b);
  return { same: [d + sa - sb, side * (cb - ca)], opposite: [d + sa + sb, -side * (ca + cb)] };
}

function cscSame(a, b, d, side) {
  const [vx, vy] = centres(a, b, d, side).same;
  const p = Math.hypot(vx, vy);
  const theta = p * p < COINCIDENT_TOL ? b : Math.atan2(vy, vx);
  return [mod2pi(side * (theta - a)), p, mod2pi(side * (b - theta))];
}

function cscOpposite(a, b, d, side) {
  const [vx, vy] = centres(a, b, d, side).opposite;
  const p2 = vx * vx + vy * vy - 4;
  if (p2 < -TANGENT_TOL) return null;
  const p = Math.sqrt(Math.max(p2, 0));
  const theta = Math.atan2(vy, vx) - Math.atan2(-2 * side, p);
  return [mod2pi(side * (theta - a)), p, mod2pi(side * (theta - b))];
}

function ccc(a, b, d, side) {
  const [vx, vy] = centres(a, b, d, side).same;
  const c = 1 - (vx * vx + vy * vy) / 8;
  if (Math.abs(c) > 1 + CCC_TOL) return null;
  const p = TWO_PI - Math.acos(Math.min(1, Math.max(-1, c)));
  const t = mod2pi(side * (Math.atan2(vy, vx) - a) + 0.5 * p);
  return [t, p, mod2pi(side * (b - a) - t + p)];
}

const SOLVERS = {
  LSL: (a, b, d) => cscSame(a, b, d, 1),
  RSR: (a, b, d) => cscSame(a, b, d, -1),
  LSR: (a, b, d) => cscOpposite(a, b, d, 1),
  RSL: (a, b, d) => cscOpposite(a, b, d, -1),
  RLR: (a, b, d) => ccc(a, b, d, -1),
  LRL: (a, b, d) => ccc(a, b, d, 1),
};

/** All six words: word -> {word, segments: [m, m, m], length} or null where it does not exist. */
export function dubinsWords(start, goal, k) {
  const [a, b, d] = normalise(start, goal, k);
  const out = {};
  for (const w of WORDS) {
    const tpq = SOLVERS[w](a, b, d);
    if (tpq === null) { out[w] = null; continue; }
    const segments = tpq.map((v) => v / k);
    out[w] = { word: w, segments, length: segments[0] + segments[1] + segments[2] };
  }
  return out;
}

/** The shortest word (or the given `word`, if it exists); ties go to the earlier word of WORDS. */
export function dubinsShortest(start, goal, k, word = null) {
  const all = dubinsWords(start, goal, k);
  if (word && all[word]) return all[word];
  const cands = WORDS.map((w) => all[w]).filter((p) => p !== null);
  const shortest = Math.min(...cands.map((p) => p.length));
  return cands.find((p) => p.length <= shortest * (1 + TIE_REL_TOL));
}

/** Drive `length` metres of one segment kind ("L", "R", "S") from `pose` with curvature k. */
function drive(pose, kind, length, k) {
  if (kind === "S") {
    return { x: pose.x + length * Math.cos(pose.heading), y: pose.y + length * Math.sin(pose.heading), heading: pose.heading };
  }
  const dth = SIGN[kind] * k * length;
  const chord = (2 * Math.sin(0.5 * k * length)) / k;
  return {
    x: pose.x + chord * Math.cos(pose.heading + 0.5 * dth),
    y: pose.y + chord * Math.sin(pose.heading + 0.5 * dth),
    heading: pose.heading + dth,
  };
}

/** Points [[x, y], ...] along `path` driven from `start`; arcs sampled every `maxAngle` rad at most. */
export function dubinsPoints(start, path, k, maxAngle = Math.PI / 90) {
  let pose = { ...start };
  const pts = [[pose.x, pose.y]];
  for (let i = 0; i < 3; i++) {
    const kind = path.word[i], len = path.segments[i];
    if (len <= 0) continue;
    const n = kind === "S" ? 1 : Math.max(2, Math.ceil((k * len) / maxAngle));
    for (let j = 1; j <= n; j++) {
      const p = drive(pose, kind, (len * j) / n, k);
      pts.push([p.x, p.y]);
    }
    pose = drive(pose, kind, len, k);
  }
  return { points: pts, end: pose };
}

/** The Dubins reference of a /plan answer: legs start -> via points (at `headings`) -> goal. */
export function dubinsReference(start, vias, goal, k, headings = [], word = null) {
  const poses = [start, ...vias.map((v, i) => ({ x: v.x, y: v.y, heading: headings[i] ?? 0 })), goal];
  const legs = [];
  for (let i = 0; i + 1 < poses.length; i++) {
    const path = dubinsShortest(poses[i], poses[i + 1], k, vias.length === 0 ? word : null);
    legs.push({ ...path, ...dubinsPoints(poses[i], path, k) });
  }
  const length = legs.reduce((sum, leg) => sum + leg.length, 0);
  const words = legs.filter((leg) => leg.length > 0).map((leg) => leg.word).join("");
  return { legs, length, word: words, points: legs.flatMap((leg, i) => (i ? leg.points.slice(1) : leg.points)) };
}
