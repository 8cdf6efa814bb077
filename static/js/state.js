// The page's state: one flat object of named fields, its defaults, its serialisation to and
// from the URL's query string (so a design can be bookmarked, shared and reloaded), the
// checks the page makes before it asks the server, and the requests built from it.

/**
 * The method menu's options (templates/index.html, rendered from the server's methods, the
 * same as GET /api/defaults' `methods`): each with its family, whether it takes the caps and
 * whether it is an input shaper. The page's method lists start from them.
 */
const MENU = [...document.querySelectorAll("#method option")].map((o) => ({
  name: o.value,
  family: o.dataset.family,
  takes_caps: "caps" in o.dataset,
  shaper: "shaper" in o.dataset,
}));
const named = (f) => MENU.filter(f).map((m) => m.name);
/**
 * Every method the server takes. `given`: explicit coefficients (the `coefficients` field),
 * as Optimise on the robot leaves them.
 */
export let METHODS = named(() => true);
/** The fitted designs (`family` "fitted"). */
export let FIT_METHODS = named((m) => m.family === "fitted");
/** The methods the peak-acceleration cap applies to (the server's max_scale; `takes_caps`). */
export let CAPPED_METHODS = named((m) => m.takes_caps);
/** The comparators (`family` "comparator"): the comparison table's rows after the fits. */
export let COMPARATOR_METHODS = named((m) => m.family === "comparator");
/** The input shapers, beside the current design on the sensitivity chart (`shaper`). */
export let SHAPER_METHODS = named((m) => m.shaper);
/** A shaper's impulses over its distinct modes at most (GET /api/defaults, `design_limits.shaper_impulses_max`). */
let shaperImpulsesMax = 729;
/** The input shapers' rules by method (GET /api/defaults, `methods[].shaper`): `periods`, `uses_ei_tolerance`, `impulses`. */
const SHAPERS = new Map();
/** True for an input shaper (it reads `damping`). */
export const isShaper = (m) => SHAPERS.has(m);
/** True for a shaper that reads `ei_tolerance` (EI and the hump EIs). */
export const usesEiTolerance = (m) => !!SHAPERS.get(m)?.uses_ei_tolerance;
export const BASES = ["ramped_sinusoid", "versine"];
/** What the sweep chart can plot on its y axis (plots/sweep.js `SWEEP_METRICS`). */
const SWEEP_Y = ["gamma", "peak", "db", "rdb", "a_rv", "delta_xy", "settling_time"];

const num = (s) => {
  if (typeof s === "number") return s;
  const t = String(s).trim();
  return t === "" ? NaN : Number(t);
};
const list = (s) =>
  Array.isArray(s)
    ? s.map(Number)
    : String(s)
        .split(/[,;\s]+/)
        .filter((x) => x !== "")
        .map(Number);

/**
 * Every field: its default, how to parse it from text, how to write it to the URL, and a
 * check returning an error message or null. `design` fields go into the design request.
 */
export const FIELDS = {
  basis: { def: "ramped_sinusoid", parse: String, design: true, check: (v) => (BASES.includes(v) ? null : "ramped_sinusoid or versine") },
  method: { def: "l1", parse: String, design: true, check: (v) => (METHODS.includes(v) ? null : "an unknown method") },
  // The design fields' ranges come from the server's limits table (GET /api/defaults,
  // `design_limits.fields`): `applyLimits` fills `limit` (and `each` for a list's elements)
  // and the checks read them. Until then a field must only be a finite number.
  harmonics: { def: 20, parse: num, design: true, check: (v) => limitCheck("harmonics", v) },
  rho: { def: 0.5, parse: num, design: true, check: (v) => limitCheck("rho", v) },
  move_time: { def: 2, parse: num, design: true, check: (v) => limitCheck("move_time", v) },
  modes: {
    def: [3.79, 15.3],
    parse: list,
    fmt: (v) => v.join(","),
    design: true,
    check: (v) => listCheck("modes", v, "mode frequencies in rad/s, comma-separated"),
  },
  // `"modes": "robot"`: each segment's modes filled from the robot at its configuration
  // (docs/method.md §4.4); the answer's `segment_modes` says what they resolved to.
  modes_robot: { def: false, parse: (s) => s === true || s === "1" || s === "true", fmt: (v) => (v ? "1" : "0"), design: true },
  window: { def: 0.1, parse: num, design: true, check: (v) => limitCheck("window", v) },
  segments: { def: 2, parse: num, design: true, check: (v) => limitCheck("segments", v) ?? (v % 2 === 0 ? null : "an even integer") },
  displacement: {
    def: [1.2, 1.2],
    parse: list,
    fmt: (v) => v.join(","),
    design: true,
    check: (v) => listCheck("displacement", v, "link displacements in rad, comma-separated"),
  },
  // The command's coefficients for method `given` (docs/optimize.md, `"method": "given"`):
  // written to the URL exactly (JS's shortest round-trip form), so a reload is the same command.
  coefficients: {
    def: [],
    parse: list,
    fmt: (v) => v.join(","),
    design: true,
    check: (v) => (v.every(Number.isFinite) ? null : "coefficients: finite numbers, comma-separated"),
  },
  damping: { def: 0, parse: num, design: true, check: (v) => limitCheck("damping", v) },
  ei_tolerance: { def: 0.05, parse: num, design: true, check: (v) => limitCheck("ei_tolerance", v) },
  // Peak motor acceleration cap (rad/s²): becomes max_scale = cap / bang-bang acceleration.
  max_accel: {
    def: null,
    parse: (s) => (s === null || String(s).trim() === "" ? null : num(s)),
    fmt: (v) => (v === null ? "" : String(v)),
    check: (v) => (v === null || (Number.isFinite(v) && v > 0) ? null : "a positive acceleration in rad/s², or empty"),
  },
  theta2: { def: 0.85, parse: num, check: (v) => (Number.isFinite(v) && v >= 0 && v <= 3.1416 ? null : "an angle in [0, π] rad") },
  overlays: {
    def: [],
    parse: (s) => String(s).split(",").filter((m) => m !== ""),
    fmt: (v) => v.join(","),
    check: (v) => (v.every((m) => FIT_METHODS.includes(m)) ? null : `methods among ${FIT_METHODS.join(", ")}`),
  },
  yaxis: { def: "f", parse: String, check: (v) => (v === "a" || v === "f" ? null : "f or a") },
  // The server log-spaces ρ from rho_min, so it must be above 0 (src/sweep.rs, rho_min).
  // Their ranges are the sweep request's (GET /api/defaults, `sweep_limits.fields`); the chart
  // draws a curve, so at least 2 points.
  sweep_min: { def: 1e-4, parse: num, check: (v) => sweepCheck("rho_min", v, "ρ min", ": above 0, since ρ is log-spaced") },
  sweep_max: { def: 100, parse: num, check: (v) => sweepCheck("rho_max", v, "ρ max") },
  sweep_points: {
    def: 40,
    parse: num,
    check: (v) => {
      const max = SWEEP_LIMITS.get("points")?.max ?? Infinity;
      return Number.isInteger(v) && v >= 2 && v <= max ? null : `an integer in 2–${max}`;
    },
  },
  sweep_simulate: { def: false, parse: (s) => s === true || s === "1" || s === "true", fmt: (v) => (v ? "1" : "0") },
  sweep_y: { def: "gamma", parse: String, check: (v) => (SWEEP_Y.includes(v) ? null : `one of ${SWEEP_Y.join(", ")}`) },
  sweep_view: { def: "rho", parse: String, check: (v) => (["rho", "pareto"].includes(v) ? null : "rho or pareto") },
  // The sweep's target (src/sweep.rs `Target`): what the marked best ρ must achieve.
  sweep_target: { def: "none", parse: (s) => (SWEEP_TARGETS.includes(s) ? s : "none") },
  sweep_target_value: { def: 5, parse: num },
  sim_view: { def: "all", parse: String, check: (v) => (["all", "residual"].includes(v) ? null : "all or residual") },
  // The robot in the slider loop (robot_live.js): on by default, off for a slow machine.
  robot_live: { def: true, parse: (s) => s === true || s === "1" || s === "true", fmt: (v) => (v ? "1" : "0") },
  sim_log: { def: false, parse: (s) => s === true || s === "1" || s === "true", fmt: (v) => (v ? "1" : "0") },
  sens_mode: { def: 0, parse: num, check: (v) => (Number.isInteger(v) && v >= 0 ? null : "an index ≥ 0") },
  sens_zeta: { def: 0, parse: num, check: (v) => (Number.isInteger(v) && v >= 0 ? null : "an index ≥ 0") },
};

/** The limits table's descriptors by field name (`modes[]`: each element of `modes`). */
const LIMITS = new Map();

/** A descriptor's range as the page words it: `1–60`, `(0, 600]`, `[0, 0.9]`. */
export function rangeText(l) {
  if (l.integer) return `${l.min}–${l.max}`;
  return `${l.min_exclusive ? "(" : "["}${l.min}, ${l.max}]`;
}

export function within(l, v) {
  const lo = l.min_exclusive ? v > l.min : v >= l.min;
  return Number.isFinite(v) && lo && v <= l.max && (!l.integer || Number.isInteger(v));
}

/** null if `v` is in the range of `field`'s descriptor, else the message naming it. */
function limitCheck(field, v) {
  const l = LIMITS.get(field);
  if (!l) return Number.isFinite(v) ? null : "a number";
  if (within(l, v)) return null;
  return `${l.integer ? "an integer" : "a number"} in ${rangeText(l)}${l.unit ? ` ${l.unit}` : ""}`;
}

/** The sweep request's descriptors by field (GET /api/defaults, `sweep_limits.fields`). */
const SWEEP_LIMITS = new Map();

/** null if `v` is in the range of the sweep's field `field`, else `what` in that range. */
function sweepCheck(field, v, what, why = "") {
  const l = SWEEP_LIMITS.get(field);
  if (!l) return Number.isFinite(v) ? null : what;
  if (within(l, v)) return null;
  const range = l.integer ? `${l.min}–${l.max}` : `${l.min_exclusive ? "(" : "["}${compact(l.min)}, ${compact(l.max)}]`;
  return `${what} in ${range}${why}`;
}

/** A list field: its length by `field`'s descriptor, each element by `field[]`'s. */
function listCheck(field, v, what) {
  const n = LIMITS.get(field);
  const each = LIMITS.get(`${field}[]`);
  const countOk = n ? within(n, v.length) : v.length >= 1;
  const itemsOk = v.every((x) => (each ? within(each, x) : Number.isFinite(x)));
  if (countOk && itemsOk) return null;
  const count = n ? `${rangeText(n)} ` : "";
  const range = each ? `, each in ${rangeText(each)}` : "";
  return `${count}${what}${range}`;
}

/** A label's number: 1e9, not 1000000000. */
const compact = (n) => (Math.abs(n) >= 1e5 ? n.toExponential().replace("e+", "e") : String(n));

/**
 * Takes the server's limits table (GET /api/defaults, `design_limits.fields`) for the
 * checks, and writes each range into the page: the `min`/`max` of a number input and every
 * `[data-range]` element's text.
 */
export function applyLimits(serverDefaults) {
  for (const l of serverDefaults?.design_limits?.fields ?? []) LIMITS.set(l.field, l);
  for (const l of serverDefaults?.sweep_limits?.fields ?? []) SWEEP_LIMITS.set(l.field, l);
  const methods = serverDefaults?.methods ?? [];
  if (methods.length) {
    METHODS = methods.map((m) => m.name);
    FIT_METHODS = methods.filter((m) => m.family === "fitted").map((m) => m.name);
    CAPPED_METHODS = methods.filter((m) => m.takes_caps).map((m) => m.name);
    COMPARATOR_METHODS = methods.filter((m) => m.family === "comparator").map((m) => m.name);
    SHAPER_METHODS = methods.filter((m) => m.shaper).map((m) => m.name);
  }
  for (const m of methods) if (m.shaper) SHAPERS.set(m.name, m.shaper);
  shaperImpulsesMax = serverDefaults?.design_limits?.shaper_impulses_max ?? shaperImpulsesMax;
  // A label shows the plain span (`0–600`, or `1–8` items); the check's message is exact.
  for (const el of document.querySelectorAll("[data-range]")) {
    const l = LIMITS.get(el.dataset.range);
    if (l) el.textContent = `${compact(l.min)}–${compact(l.max)}${l.kind === "count" ? "," : ""}`;
  }
  for (const el of document.querySelectorAll("input[type=number][data-field]")) {
    const l = LIMITS.get(el.dataset.field);
    if (!l) continue;
    el.min = String(l.min);
    el.max = String(l.max);
  }
}

export function defaultState(serverDefaults) {
  const s = {};
  for (const [k, f] of Object.entries(FIELDS)) s[k] = structuredClone(f.def);
  // GET /api/defaults: `design` is the server's benchmark design request (docs/method.md §2 names).
  const req = serverDefaults?.design;
  if (req) {
    for (const k of Object.keys(FIELDS)) {
      if (!FIELDS[k].design || !(k in req) || k === "method" || k === "basis") continue;
      const v = req[k];
      if (k === "modes" && Array.isArray(v) && v.every((x) => typeof x === "number")) s.modes = v;
      else if (k !== "modes" && v !== null && v !== undefined) s[k] = v;
    }
  }
  return s;
}

/**
 * Reads the fields present in the URL's query over `base`. A value that fails its field's
 * check is not taken: it is returned in `ignored` ({field, value, why}) for the page to name,
 * and so is an unknown parameter.
 */
export function fromUrl(base, search = location.search) {
  const s = structuredClone(base);
  const ignored = [];
  const q = new URLSearchParams(search);
  for (const [k, text] of q) {
    const f = FIELDS[k];
    if (!f) {
      ignored.push({ field: k, value: text, why: "not a parameter of this page" });
      continue;
    }
    const v = f.parse(text);
    const why = f.check ? f.check(v) : null;
    if (why) ignored.push({ field: k, value: text, why });
    else s[k] = v;
  }
  return { state: s, ignored };
}

export function toQuery(s) {
  const q = new URLSearchParams();
  for (const [k, f] of Object.entries(FIELDS)) {
    const v = s[k];
    const text = f.fmt ? f.fmt(v) : String(v);
    const def = f.fmt ? f.fmt(f.def) : String(f.def);
    // Design fields always (a bookmark must not depend on the next version's defaults),
    // but for an empty one (coefficients, unless the method is `given`).
    if ((f.design && text !== "") || text !== def) q.set(k, text);
  }
  return q.toString();
}

/**
 * Field name → message for every field whose value fails its check, its own or one across
 * fields. `gearRatio` is the one the bang-bang acceleration is computed with.
 */
/** The sweep targets of POST /api/sweep (`target.kind`), and "none". */
export const SWEEP_TARGETS = ["none", "least_residual_vibration", "max_gamma", "max_peak_acceleration", "max_scaled_magnitude_db", "max_residual_magnitude_db"];

/** The sweep request's `target`, or null. */
export function sweepTarget(s) {
  if (s.sweep_target === "none") return null;
  if (s.sweep_target === "least_residual_vibration") return { kind: s.sweep_target };
  return { kind: s.sweep_target, value: s.sweep_target_value };
}

export function check(s, { gearRatio = 5 } = {}) {
  const errs = {};
  for (const [k, f] of Object.entries(FIELDS)) {
    if (!f.check) continue;
    const m = f.check(s[k]);
    if (m) errs[k] = m;
  }
  if (!errs.sweep_min && !errs.sweep_max && !(s.sweep_max > s.sweep_min)) errs.sweep_max = "ρ max must exceed ρ min";
  // The server's checks of the target (src/sweep.rs, SweepRequest::validate).
  if (s.sweep_target === "least_residual_vibration" && !s.sweep_simulate) errs.sweep_target = "least a_rv needs “simulate each” (a_rv is simulated)";
  const v = s.sweep_target_value;
  if (["max_gamma", "max_peak_acceleration"].includes(s.sweep_target) && !(Number.isFinite(v) && v > 0)) errs.sweep_target_value = "a cap > 0";
  if (s.sweep_target.endsWith("_db") && !Number.isFinite(v)) errs.sweep_target_value = "a level in dB";
  if (!errs.method && !errs.coefficients && s.method === "given" && !s.coefficients.length) {
    errs.method = "given coefficients come from Optimise on the robot → Use as design: choose a design method";
  }
  // The server refuses a shaper that lasts longer than the move (a 422 on move_time).
  if (!errs.method && !errs.modes && !errs.move_time && !errs.damping) {
    const why = comparatorUnavailable(s, s.method);
    if (why) errs.method = `${why}: a longer move or another method`;
  }
  // The cap becomes max_scale = cap / bang-bang acceleration, which the server takes in
  // (1, 1e6]: a cap at or under the bang-bang's (which no smooth command reaches) is refused
  // here, not raised above it.
  if (!errs.max_accel && s.max_accel !== null && CAPPED_METHODS.includes(s.method) && !errs.displacement && !errs.move_time) {
    const bb = bangBangAcceleration(s, gearRatio);
    if (s.max_accel <= bb) errs.max_accel = `a cap above ${roundUp(bb)} rad/s², the bang-bang acceleration, which no smooth command reaches (or empty for none)`;
  }
  return errs;
}

/** `x` > 0 rounded up to 4 significant digits: a bound that, typed back, still passes. */
function roundUp(x) {
  const near = +x.toPrecision(4);
  if (near >= x) return near;
  const p = 10 ** (Math.floor(Math.log10(x)) - 3);
  return +(Math.ceil(x / p) * p).toPrecision(4);
}

/** 4 r D / T²: the bang-bang motor acceleration of the largest joint move (rad/s²). */
export function bangBangAcceleration(s, gearRatio = 5) {
  const d = Math.max(...s.displacement.map(Math.abs));
  return (4 * gearRatio * d) / (s.move_time * s.move_time);
}

/**
 * The design request of the state (docs/method.md §2 field names). Options: `method` to override
 * it, `sampleRate` (Hz; omitted = the server's 2 kHz default), `noRho` to leave ρ to the
 * server (comparators ignore it, so their requests — and caches — do not change with ρ).
 */
export function designRequest(s, { method, sampleRate, noRho = false, gearRatio = 5 } = {}) {
  const m = method ?? s.method;
  const req = {
    basis: s.basis,
    method: m,
    harmonics: s.harmonics,
    move_time: s.move_time,
    modes: s.modes_robot ? "robot" : s.modes,
    window: s.window,
    segments: s.segments,
    displacement: s.displacement,
  };
  if (!noRho) req.rho = s.rho;
  if (isShaper(m)) {
    req.damping = s.damping;
    req.ei_tolerance = s.ei_tolerance;
  }
  // check() refuses a cap at or under the bang-bang acceleration, so max_scale > 1 here.
  if (s.max_accel !== null && CAPPED_METHODS.includes(m)) {
    req.max_scale = s.max_accel / bangBangAcceleration(s, gearRatio);
  }
  if (m === "given") req.coefficients = s.coefficients;
  if (sampleRate) req.sample_rate = sampleRate;
  return req;
}

/** A rate that keeps a live chart near 500–2000 samples whatever the move time. */
export function liveSampleRate(moveTime) {
  return Math.min(250, Math.max(10, Math.round(2000 / moveTime)));
}

/**
 * How long the input shaper `method` lasts for the state's modes (s), or 0 for any other
 * method: by the server's rule (GET /api/defaults, `methods[].shaper.periods`, docs/api.md):
 * `periods` damped periods 2π/(ω√(1−ζ²)) per distinct mode, the durations added up, and a
 * duration ≥ move_time refused with a 422 on `move_time`.
 *
 * The page needs the copy: it asks for every comparator on every design change, and a
 * refused request, even one whose error is caught, is logged by the browser as a console
 * error ("Failed to load resource: … 422"). So the page says why instead of asking.
 */
export function shaperDuration(s, method) {
  const z = s.damping;
  const per = SHAPERS.get(method)?.periods;
  if (!per) return 0;
  return [...new Set(s.modes)].reduce((sum, w) => sum + (per * TAU) / (w * Math.sqrt(1 - z * z)), 0);
}

const TAU = 2 * Math.PI;

/** Null if comparator `method` can run on the state's move, else the reason it cannot. */
export function comparatorUnavailable(s, method) {
  const name = SHAPER_NAMES[method] ?? method;
  const d = shaperDuration(s, method);
  if (d > 0 && d >= s.move_time) {
    return `the ${name} shaper lasts ${d.toFixed(3)} s for these modes, longer than the move (T = ${s.move_time} s)`;
  }
  const per = SHAPERS.get(method)?.impulses;
  const modes = new Set(s.modes).size;
  if (per && per ** modes > shaperImpulsesMax) {
    return `the ${name} shaper convolved over ${modes} modes has ${per}^${modes} impulses, over the server's ${shaperImpulsesMax}`;
  }
  return null;
}

/** The shapers' names in the page's messages. */
const SHAPER_NAMES = { zv: "ZV", zvd: "ZVD", ei: "EI", mzv: "MZV", "2hump_ei": "2-hump EI", "3hump_ei": "3-hump EI" };
