// Turns API results into the columns the charts draw. The server sends series already
// columnar ({"t": [...], "f": [...]}); these functions only pick the columns out, so a
// change in the API's shape is fixed here and nowhere else.

const first = (obj, ...names) => {
  for (const n of names) if (obj && obj[n] !== undefined && obj[n] !== null) return obj[n];
  return undefined;
};

/** {omega, db, windows, troughs} from a POST /api/spectrum result. */
export function spectrum(r) {
  const omega = first(r, "omega", "frequencies", "frequency", "w");
  let db = first(r, "magnitude_db", "db");
  const mag = first(r, "magnitude", "abs");
  if (!db && mag) db = mag.map((m) => 20 * Math.log10(Math.max(m, 1e-300)));
  return {
    omega,
    db,
    windows: (first(r, "windows") ?? []).map((w) => ({ mode: w.mode, low: w.low, high: w.high })),
    troughs: first(r, "troughs") ?? [],
  };
}

/** One curve per (mode, damping): {mode, damping, ratio, value, width, tolerance}. */
export function sensitivity(r) {
  const curves = first(r, "curves") ?? [];
  const tol = first(r, "tolerance");
  return {
    tolerance: tol,
    curves: curves.map((c) => ({
      mode: first(c, "mode", "omega_design", "design_frequency"),
      damping: first(c, "damping", "zeta"),
      ratio: first(c, "ratio", "frequency_ratio", "omega_ratio", "x"),
      value: first(c, "amplitude", "residual", "value", "vibration", "y"),
      width: first(c, "band_width", "width", "insensitivity"),
      band: first(c, "band"),
    })),
  };
}

/** {theta2: [...], modes: [[ω1...], [ω2...]]} (damped, rad/s) from GET /api/modes. */
export function modesTable(r) {
  const rows = Array.isArray(r) ? r : first(r, "table", "rows", "modes");
  if (Array.isArray(rows) && rows.length && typeof rows[0] === "object") {
    const theta2 = rows.map((row) => row.theta2);
    const n = Math.max(...rows.map((row) => (Array.isArray(row.damped) ? row.damped.length : 1)));
    const modes = [];
    for (let i = 0; i < n; i++) modes.push(rows.map((row) => (Array.isArray(row.damped) ? row.damped[i] : row.damped)));
    return { theta2, modes };
  }
  // columnar {theta2: [...], damped: [[...], [...]]}
  const theta2 = first(r, "theta2");
  const damped = first(r, "damped");
  return { theta2, modes: Array.isArray(damped?.[0]) ? damped : [damped] };
}

function column(obj, ...names) {
  const v = first(obj, ...names);
  return v;
}

/** The simulation's time series and metrics, as the charts use them. */
export function simulation(r) {
  const s = first(r, "series", "time_series", "samples") ?? r;
  const t = column(s, "t", "time");
  const ee = column(s, "end_effector_acceleration", "ee_acceleration", "a_ee");
  let eeAbs = ee;
  if (Array.isArray(ee?.[0])) eeAbs = ee[0].map((_, k) => Math.hypot(ee[0][k], ee[1][k]));
  const m = first(r, "metrics") ?? {};
  return {
    t,
    desired: column(s, "motor_desired", "desired_motor_angle", "desired"),
    actual: column(s, "motor_actual", "motor_angle", "actual"),
    torque: column(s, "torque", "motor_torque"),
    linkAcc: column(s, "link_acceleration", "link_accel"),
    ee: eeAbs,
    metrics: {
      a_rv: first(m, "a_rv"),
      delta_xy: first(m, "delta_xy"),
      settling_time: first(m, "settling_time"),
      tolerance: first(m, "settling_tolerance", "tolerance"),
      peak_torque: first(m, "peak_torque"),
      link_deviation: first(m, "link_deviation"),
    },
  };
}

/** {rho: [...], methods: [{method, gamma, peak, db}]} from a sweep result. */
export function sweep(r) {
  const pts = first(r, "points", "results") ?? [];
  const byMethod = new Map();
  for (const p of pts) {
    const m = p.method;
    if (!byMethod.has(m)) byMethod.set(m, []);
    byMethod.get(m).push(p);
  }
  const rhoSet = [...new Set(pts.map((p) => p.rho))].sort((a, b) => a - b);
  const methods = [...byMethod.entries()].map(([method, list]) => {
    const at = new Map(list.map((p) => [p.rho, p]));
    const col = (f) => rhoSet.map((x) => (at.has(x) ? f(at.get(x)) : null));
    return {
      method,
      gamma: col((p) => p.gamma ?? null),
      peak: col((p) => (Array.isArray(p.peak_acceleration) ? Math.max(...p.peak_acceleration) : p.peak_acceleration ?? null)),
      db: col((p) => p.scaled_magnitude_db ?? null),
    };
  });
  return { rho: rhoSet, methods, best: first(r, "best") };
}
