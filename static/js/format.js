// Number formatting for the page: a value, a list of values (one per motor), Hz from rad/s.

const TAU = 2 * Math.PI;

/** `v` to `digits` significant digits; "–" for none, ∞ for infinities, exponents off 1e-3…1e5. */
export function fmt(v, digits = 4) {
  if (v === null || v === undefined || Number.isNaN(v)) return "–";
  if (!Number.isFinite(v)) return v > 0 ? "∞" : "−∞";
  const a = Math.abs(v);
  if (a !== 0 && (a >= 1e5 || a < 1e-3)) return v.toExponential(digits - 1).replace("e+", "e");
  return String(+v.toPrecision(digits));
}

export const fmtList = (xs, d = 4) => (Array.isArray(xs) ? xs.map((x) => fmt(x, d)).join(" / ") : fmt(xs, d));

/** A frequency in rad/s written in Hz. */
export const hz = (w) => fmt(w / TAU, 3);

/**
 * A settling time as a state: the number (s) when the move settled, else "not settled by
 * T_sim = … s" (`metrics.settled` false: |a| is still above the tolerance at the end).
 */
export function settling(metrics, tEnd) {
  if (metrics.settled === false) return `not settled by T_sim = ${fmt(tEnd, 3)} s`;
  return fmt(metrics.settling_time, 3);
}
