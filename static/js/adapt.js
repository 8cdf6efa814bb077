// Turns API results into the columns the charts draw. The server sends series already
// columnar ({"t": [...], "f": [...]}); these functions only pick the columns out, so a
// change in the API's shape is fixed here and nowhere else.

const first = (obj, ...names) => {
  for (const n of names) if (obj && obj[n] !== undefined && obj[n] !== null) return obj[n];
  return undefined;
};

/**
 * {omega, db, bangBangDb, windows, troughs} from a POST /api/spectrum result: |A(ω)| of the
 * unit-move command in dB, the bang-bang's for reference, the windows and each trough.
 */
export function spectrum(r) {
  const omega = first(r, "omega", "frequencies");
  const toDb = (m) => m && m.map((x) => 20 * Math.log10(Math.max(x, 1e-300)));
  const windows = first(r, "windows") ?? [];
  return {
    omega,
    db: first(r, "magnitude_db") ?? toDb(first(r, "magnitude")),
    bangBangDb: first(r, "bang_bang_db") ?? toDb(first(r, "bang_bang_magnitude")),
    windows: windows.map((w) => ({ mode: w.mode, low: w.low, high: w.high })),
    troughs: windows.map((w) => ({
      mode: w.mode,
      omega: first(w, "trough_omega", "mode"),
      depth_db: first(w, "depth_db"),
    })),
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
      band: first(c, "band"),
      width: c.band ? c.band.width : first(c, "band_width", "width"),
    })),
  };
}

/** {theta2: [...], modes: [[ω1...], [ω2...]]} (damped, rad/s) from GET /api/modes. */
export function modesTable(r) {
  // one configuration: {theta2: 1.2, damped: [ω1, ω2], ...}
  if (r && typeof r.theta2 === "number") return { theta2: [r.theta2], modes: r.damped.map((w) => [w]) };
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
    commandEnd: first(r, "command_end"),
    t,
    desired: column(s, "motor_desired", "desired_motor_angle", "desired"),
    actual: column(s, "motor_actual", "motor_angle", "actual"),
    torque: column(s, "motor_torque", "torque"),
    linkAcc: column(s, "link_acceleration", "link_accel"),
    ee: eeAbs,
    metrics: {
      a_rv: first(m, "a_rv"),
      delta_xy: first(m, "delta_xy"),
      settling_time: first(m, "settling_time"),
      settled: first(m, "settled"),
      tolerance: first(m, "settling_tolerance", "tolerance"),
      peak_torque: first(m, "peak_torque"),
      link_deviation: first(m, "link_deviation"),
    },
  };
}

/**
 * {rho: [...], methods: [{method, gamma, peak, db}], best} from a sweep result, which is
 * columnar: {rho: [...], methods: [{method, gamma: [...], peak_acceleration: [...], ...}]}
 * with null where a point failed.
 */
export function sweep(r) {
  const peak = (v) => (Array.isArray(v) ? Math.max(...v) : v ?? null);
  return {
    rho: r.rho,
    methods: (r.methods ?? []).map((m) => ({
      method: m.method,
      gamma: m.gamma,
      peak: (m.peak_acceleration ?? []).map(peak),
      db: m.scaled_magnitude_db,
    })),
    best: r.best ?? null,
  };
}
