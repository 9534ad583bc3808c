// The page's view of the geographic frame: the service plans a "frame": "wgs84" request in a
// transverse Mercator plane centred on the mission (its answer states the PROJ string). The page
// draws that plane, in metres, with latitude/longitude tick labels, and converts what the user
// drags in it back to latitude, longitude and course. For that it uses the spherical transverse
// Mercator on the Gaussian sphere at the centre (radius sqrt(M N)): within the service's extent
// (9 km of the central meridian) it is the service's ellipsoidal plane to well under a metre, and
// everything drawn from an answer uses the answer's own plane coordinates.

const A = 6378137.0, E2 = 0.00669437999014; // WGS 84
const RAD = Math.PI / 180;

function wrap180(deg) { return ((deg + 180) % 360 + 360) % 360 - 180; }

export class GeoView {
  constructor(lat0, lon0) {
    this.lat0 = lat0; this.lon0 = lon0;
    const s = Math.sin(lat0 * RAD), w = 1 - E2 * s * s;
    this.R = Math.sqrt((A * (1 - E2)) / (w * Math.sqrt(w)) * (A / Math.sqrt(w)));
    this.phi0 = lat0 * RAD;
  }

  /** The centre the service picks: the middle of the latitudes and of the longitudes (around the first). */
  static around(points) {
    const lats = points.map((p) => p.lat), rel = points.map((p) => wrap180(p.lon - points[0].lon));
    const lat0 = 0.5 * (Math.min(...lats) + Math.max(...lats));
    const lon0 = wrap180(points[0].lon + 0.5 * (Math.min(...rel) + Math.max(...rel)));
    return new GeoView(lat0, lon0);
  }

  toPlane(lat, lon) {
    const phi = lat * RAD, dl = wrap180(lon - this.lon0) * RAD;
    const b = Math.cos(phi) * Math.sin(dl);
    return { x: this.R * Math.atanh(b), y: this.R * (Math.atan2(Math.tan(phi), Math.cos(dl)) - this.phi0) };
  }

  toLatLon(x, y) {
    const d = y / this.R + this.phi0;
    const lat = Math.asin(Math.sin(d) / Math.cosh(x / this.R)) / RAD;
    return { lat, lon: wrap180(this.lon0 + Math.atan2(Math.sinh(x / this.R), Math.cos(d)) / RAD) };
  }

  /** Meridian convergence (rad) at (lat, lon): the angle from true north to grid north, clockwise. */
  convergence(lat, lon) {
    return Math.atan(Math.tan(wrap180(lon - this.lon0) * RAD) * Math.sin(lat * RAD));
  }

  /** Course (deg, clockwise from true north) -> heading in the plane (rad, counter-clockwise from +x). */
  heading(course, lat, lon) { return Math.PI / 2 - course * RAD + this.convergence(lat, lon); }

  /** Heading in the plane (rad) -> course (deg, in [0, 360)). */
  course(heading, lat, lon) {
    const c = (Math.PI / 2 - heading + this.convergence(lat, lon)) / RAD;
    return ((c % 360) + 360) % 360;
  }
}

/** Digits that show a step of `stepDeg` degrees. */
export function degreeDigits(stepDeg) {
  return Math.max(0, Math.min(8, Math.ceil(-Math.log10(stepDeg)) + 1));
}
