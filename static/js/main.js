// The workbench page: wires the controls to the state, the state to the URL, and both to
// the API and the charts. Live requests (the ρ slider) go through a channel that keeps one
// request in flight and only the newest waiting, so a drag redraws at the speed of the
// server and a stale answer never overwrites a newer one.

import * as api from "./api.js";
import * as adapt from "./adapt.js";
import { Jobs } from "./jobs.js";
import { COLORS, METHOD_LABELS, createPlots } from "./plots.js";
import {
  CAPPED_METHODS,
  FIELDS,
  FIT_METHODS,
  bangBangAcceleration,
  check as checkFields,
  comparatorUnavailable,
  defaultState,
  designRequest,
  fromUrl,
  liveSampleRate,
  toQuery,
} from "./state.js";

const $ = (id) => document.getElementById(id);
const TAU = 2 * Math.PI;
const COMPARATORS = ["bang_bang", "polynomial", "zv", "zvd", "ei"];
const SHAPERS = ["zv", "zvd", "ei"];
const THETA2_GRID = Array.from({ length: 64 }, (_, i) => (Math.PI * i) / 63);

let state;
let server = { gearRatio: 5, torqueLimits: [2.47, 1.35] };
let plots;
let jobs;
const cache = new Map(); // request key → Promise of a design / spectrum / sensitivity
const sims = new Map(); // design key → simulation result (adapted)
let current = null; // the newest drawn design result
let lastSweep = null; // {curves, id}
let lastSim = null; // {id}
let modesTable = null;

window.cmdshape = window.cmdshape ?? { draws: {} };

/** The state's failed checks; the cap's is against the bang-bang of the server's gear ratio. */
const check = (s) => checkFields(s, { gearRatio: server.gearRatio });

// ---------------------------------------------------------------- formatting

function fmt(v, digits = 4) {
  if (v === null || v === undefined || Number.isNaN(v)) return "–";
  if (!Number.isFinite(v)) return v > 0 ? "∞" : "−∞";
  const a = Math.abs(v);
  if (a !== 0 && (a >= 1e5 || a < 1e-3)) return v.toExponential(digits - 1).replace("e+", "e");
  return String(+v.toPrecision(digits));
}
const fmtList = (xs, d = 4) => (Array.isArray(xs) ? xs.map((x) => fmt(x, d)).join(" / ") : fmt(xs, d));
const hz = (w) => fmt(w / TAU, 3);

function setStatus(text, cls = "") {
  const el = $("status");
  el.textContent = text;
  el.className = `status ${cls}`;
}

// ---------------------------------------------------------------- errors beside controls

const FIELD_ALIASES = {
  max_scale: "max_accel",
  rho_min: "sweep_min",
  rho_max: "sweep",
  points: "sweep",
  methods: "sweep",
  target: "sweep",
  sweep_max: "sweep",
  sweep_points: "sweep",
  robot: "simulate",
  controller: "simulate",
  simulation: "simulate",
  trajectory: "simulate",
};

function errorSlot(field) {
  if (!field) return null;
  let f = String(field).replace(/^design\./, "");
  f = f.split(/[.[]/)[0];
  f = FIELD_ALIASES[f] ?? f;
  return $(`err-${f}`) ? f : null;
}

const shown = new Map(); // slot → source that set it

function showError(source, err, fallbackSlot = null) {
  const slot = errorSlot(err.field) ?? fallbackSlot;
  const text = err.field ? `${err.message}` : err.message;
  if (slot) {
    $(`err-${slot}`).textContent = text;
    $(slot)?.setAttribute("aria-invalid", "true");
    shown.set(slot, source);
  } else {
    const b = $("banner");
    b.textContent = text;
    b.hidden = false;
    shown.set("banner", source);
  }
}

function clearErrors(source) {
  for (const [slot, src] of [...shown]) {
    if (src !== source) continue;
    shown.delete(slot);
    if (slot === "banner") {
      $("banner").hidden = true;
      continue;
    }
    $(`err-${slot}`).textContent = "";
    $(slot)?.removeAttribute("aria-invalid");
  }
}

// ---------------------------------------------------------------- a live request channel

/**
 * One request in flight, the newest waiting; answers older than the drawn one are dropped,
 * and so are errors: a request older than the drawn result failing says nothing about it.
 */
function channel(run, apply, fail) {
  let inflight = null;
  let pending = null;
  let seq = 0;
  let applied = 0;
  const fire = (p) => {
    const my = ++seq;
    const ctrl = new AbortController();
    inflight = { ctrl, my };
    const t0 = performance.now();
    run(p, ctrl.signal)
      .then(
        (r) => {
          if (my > applied) {
            applied = my;
            apply(r, p, { seq: my, ms: performance.now() - t0 });
          }
        },
        (e) => {
          if (e.name !== "AbortError" && my > applied) fail(e, p);
        },
      )
      .finally(() => {
        inflight = null;
        if (pending !== null) {
          const q = pending;
          pending = null;
          fire(q);
        }
      });
  };
  return {
    /** `replace`: abort the request in flight (its answer is of no use any more). */
    push(p, { replace = false } = {}) {
      if (inflight) {
        pending = p;
        if (replace) inflight.ctrl.abort();
        return;
      }
      fire(p);
    },
  };
}

function cached(key, make) {
  if (!cache.has(key)) {
    const p = make();
    cache.set(key, p);
    p.catch(() => cache.delete(key));
    if (cache.size > 300) cache.delete(cache.keys().next().value);
  }
  return cache.get(key);
}

// ---------------------------------------------------------------- requests

const liveReq = (s, method) =>
  designRequest(s, { method, sampleRate: liveSampleRate(s.move_time), gearRatio: server.gearRatio });
const comparatorReq = (s, method) =>
  designRequest(s, { method, sampleRate: liveSampleRate(s.move_time), noRho: true, gearRatio: server.gearRatio });
const fullReq = (s, method) => designRequest(s, { method, gearRatio: server.gearRatio });
const keyOf = (x) => JSON.stringify(x);

function designCached(req, signal) {
  if (!FIT_METHODS.includes(req.method)) return cached(`d|${keyOf(req)}`, () => api.design(req));
  return api.design(req, signal);
}

function spectrumCached(req, signal) {
  const body = { design: req };
  if (!FIT_METHODS.includes(req.method)) return cached(`s|${keyOf(req)}`, () => api.spectrum(body));
  return api.spectrum(body, signal);
}

function sensitivityCached(req, signal) {
  const body = { design: req };
  if (!FIT_METHODS.includes(req.method)) return cached(`n|${keyOf(req)}`, () => api.sensitivity(body));
  return api.sensitivity(body, signal);
}

// ---------------------------------------------------------------- the live design

const designChannel = channel(
  async (s, signal) => {
    const overlays = s.overlays.filter((m) => m !== s.method);
    const [cur, ...ov] = await Promise.all([
      designCached(liveReq(s, s.method), signal),
      ...overlays.map((m) => designCached(liveReq(s, m), signal)),
    ]);
    return { cur, ov };
  },
  ({ cur, ov }, s, { seq, ms }) => {
    clearErrors("design");
    current = cur;
    plots.profile.draw({ current: cur, overlays: ov, yaxis: s.yaxis, moveTime: s.move_time, seq, rho: s.rho });
    showNumbers(cur, ms);
    updateCompareCurrent(cur, s);
    if (designValid(state)) setStatus(`design ${fmt(cur.solver?.time_ms, 3)} ms · round trip ${fmt(ms, 3)} ms`);
  },
  (e) => {
    showError("design", e, "method");
    setStatus("design failed", "error");
  },
);

const spectrumChannel = channel(
  async (s, signal) => adapt.spectrum(await spectrumCached(liveReq(s, s.method), signal)),
  (sp, s, { seq }) => {
    clearErrors("spectrum");
    plots.spectrum.draw({ current: sp, windows: sp.windows, seq, rho: s.rho });
    showTroughs(sp);
  },
  (e) => showError("spectrum", e, "method"),
);

const sensChannel = channel(
  async (s, signal) => {
    const methods = [s.method, ...SHAPERS];
    const out = await Promise.all(
      methods.map((m, i) =>
        i > 0 && comparatorUnavailable(s, m)
          ? null
          : sensitivityCached(i === 0 ? liveReq(s, m) : comparatorReq(s, m), i === 0 ? signal : undefined),
      ),
    );
    return out.map((r) => r && adapt.sensitivity(r));
  },
  (results, s) => {
    clearErrors("sensitivity");
    drawSensitivity(results, s);
  },
  (e) => showError("sensitivity", e, "method"),
);

function drawSensitivity(results, s) {
  const [cur] = results;
  const modeSel = $("sens_mode");
  const zetaSel = $("sens_zeta");
  const modeVals = [...new Set(cur.curves.map((c) => c.mode))];
  const zetaVals = [...new Set(cur.curves.map((c) => c.damping))];
  const fill = (sel, vals, text, value) => {
    const want = vals.map((v, i) => `${i}:${v}`).join("|");
    if (sel.dataset.opts !== want) {
      sel.replaceChildren(...vals.map((v, i) => new Option(text(v, i), String(i))));
      sel.dataset.opts = want;
    }
    sel.value = String(Math.min(value, vals.length - 1));
  };
  fill(modeSel, modeVals, (v, i) => `ω${i + 1} = ${fmt(v)}`, s.sens_mode);
  fill(zetaSel, zetaVals, (v) => fmt(v), s.sens_zeta);
  const mode = modeVals[Number(modeSel.value)];
  const zeta = zetaVals[Number(zetaSel.value)];
  const pick = (r) =>
    r.curves.find((c) => c.mode === mode && c.damping === zeta) ??
    r.curves.find((c) => c.damping === zeta) ??
    r.curves[0];
  const labels = [`${METHOD_LABELS[s.method]} (current)`, "ZV", "ZVD", "EI"];
  const colors = [COLORS.current, COLORS.zv, COLORS.zvd, COLORS.ei];
  const missing = results.map((r, i) => (r ? null : labels[i])).filter(Boolean);
  $("sens-note").textContent = missing.length
    ? `${missing.join(", ")}: longer than the move, not shown`
    : "shaded: under the tolerance";
  const curves = results
    .map((r, i) => {
      if (!r) return null;
      const c = pick(r);
      if (!c || !c.ratio) return null;
      return { label: labels[i], color: colors[i], current: i === 0, ratio: c.ratio, value: c.value, width: c.width };
    })
    .filter(Boolean);
  if (curves.length) plots.sens.draw({ curves, tolerance: cur.tolerance });
}

// ---------------------------------------------------------------- numbers and table

function showNumbers(d, ms) {
  $("n-gamma").textContent = fmt(d.gamma, 5);
  $("n-scale").textContent = fmt(d.scale, 5);
  $("n-peak").textContent = fmtList(d.peak_acceleration, 4);
  $("n-sdb").textContent = `${fmt(d.scaled_magnitude_db, 4)} dB`;
  $("n-rdb").textContent = `${fmt(d.residual_magnitude_db, 4)} dB`;
  $("n-fit").textContent = `${fmt(d.fit_error_l2, 3)} / ${fmt(d.fit_error_l1, 3)}`;
  $("n-max").textContent = fmt(d.max_abs_profile, 5);
  const sv = d.solver ?? {};
  const it = sv.iterations ? `, ${sv.iterations} it` : "";
  const rounds = sv.rounds > 1 ? `, ${sv.rounds} rounds` : "";
  $("n-solver").textContent = `${sv.status ?? "–"}${it}${rounds}, ${fmt(sv.time_ms, 3)} ms`;
  $("n-solver").title = `status ${sv.status}; iterations ${sv.iterations}; rounds ${sv.rounds}; active rows ${sv.active_rows}; ${sv.time_ms} ms`;
  // the peak-acceleration cap, in G
  const bb = d.bang_bang_acceleration?.length ? Math.max(...d.bang_bang_acceleration) : bangBangAcceleration(state, server.gearRatio);
  const capHint = $("max-accel-hint");
  if (!CAPPED_METHODS.includes(state.method)) capHint.textContent = "Applies to constrained L2 and L1 only.";
  else if (state.max_accel === null) capHint.textContent = `Bang-bang: ${fmt(bb)} rad/s²; this design peaks at ${fmt(Math.max(...d.peak_acceleration))}.`;
  else capHint.textContent = `G ≤ ${fmt(state.max_accel / bb)} (bang-bang ${fmt(bb)} rad/s²).`;
}

function showSimNumbers() {
  const cur = sims.get(keyOf(fullReq(state)));
  const bb = sims.get(keyOf(fullReq(state, "bang_bang")));
  const pair = (f, scale = 1, d = 3) => {
    const a = cur ? fmt(f(cur) * scale, d) : "–";
    const b = bb ? fmt(f(bb) * scale, d) : "–";
    return `${a} <span class="ref">(${b})</span>`;
  };
  $("n-arv").innerHTML = pair((r) => r.metrics.a_rv);
  $("n-delta").innerHTML = pair((r) => r.metrics.delta_xy, 1000);
  const ts = (r) => `${r.metrics.settled === false ? "≥ " : ""}${fmt(r.metrics.settling_time, 3)}`;
  $("n-ts").innerHTML = `${cur ? ts(cur) : "–"} <span class="ref">(${bb ? ts(bb) : "–"})</span>`;
}

function showTroughs(sp) {
  const el = $("troughs");
  const tr = sp.troughs ?? [];
  if (!tr.length) {
    el.textContent = "";
    return;
  }
  el.textContent =
    "window attenuation vs bang-bang: " +
    tr
      .map((t) => {
        const w = t.omega ?? t.mode;
        return `${fmt(w)} rad/s (${hz(w)} Hz) ${fmt(t.depth_db, 3)} dB`;
      })
      .join(" · ");
}

const compareRows = new Map(); // method → {tr, result}

function rowFor(method) {
  if (compareRows.has(method)) return compareRows.get(method);
  const tr = document.createElement("tr");
  tr.dataset.method = method;
  const tbody = $("compare").tBodies[0];
  tbody.append(tr);
  const row = { tr, result: null };
  compareRows.set(method, row);
  return row;
}

function renderCompare() {
  const order = [state.method, ...COMPARATORS.filter((m) => m !== state.method)];
  const tbody = $("compare").tBodies[0];
  for (const [m, row] of compareRows) if (!order.includes(m)) (row.tr.remove(), compareRows.delete(m));
  for (const m of order) {
    const row = rowFor(m);
    tbody.append(row.tr);
    const r = row.result && !row.result.unavailable ? row.result : null;
    const why = row.result?.unavailable;
    const sim = sims.get(keyOf(fullReq(state, m)));
    row.tr.className = m === state.method ? "current" : "";
    const name = `<span class="swatch" style="background:${m === state.method ? COLORS.current : COLORS[m]}"></span>${METHOD_LABELS[m]}${m === state.method ? " (current)" : ""}`;
    const cells = [
      r ? fmt(Math.max(...r.peak_acceleration), 4) : "…",
      r ? fmt(r.scaled_magnitude_db, 4) : "…",
      r ? fmt(r.residual_magnitude_db, 4) : "…",
      sim ? fmt(sim.metrics.a_rv, 3) : "–",
      sim ? fmt(sim.metrics.delta_xy * 1000, 3) : "–",
      sim ? `${sim.metrics.settled === false ? "≥ " : ""}${fmt(sim.metrics.settling_time, 3)}` : "–",
    ];
    if (why) {
      row.tr.innerHTML = `<td>${name}</td><td colspan="6" class="na" title="${why}">n/a: longer than the move</td>`;
      continue;
    }
    row.tr.innerHTML = `<td>${name}</td>${cells.map((c) => `<td>${c}</td>`).join("")}`;
  }
}

function updateCompareCurrent(d, s) {
  rowFor(s.method).result = d;
  renderCompare();
}

async function refreshComparators(s) {
  await Promise.all(
    COMPARATORS.filter((m) => m !== s.method).map(async (m) => {
      const why = comparatorUnavailable(s, m);
      if (why) {
        rowFor(m).result = { unavailable: why };
        return;
      }
      try {
        rowFor(m).result = await designCached(comparatorReq(s, m));
      } catch (e) {
        rowFor(m).result = null;
        if (m === "bang_bang") showError("comparators", e, "method");
      }
    }),
  );
  if (s === state) renderCompare();
}

// ---------------------------------------------------------------- the natural frequencies

async function loadModesTable() {
  try {
    modesTable = adapt.modesTable(await api.modes(THETA2_GRID));
    drawModes();
  } catch (e) {
    plots.modes.clear(`natural frequencies unavailable: ${e.message}`);
  }
}

function drawModes() {
  if (!modesTable) return;
  plots.modes.draw({ table: modesTable, designModes: state.modes, theta2: state.theta2 });
  updateTheta2Hint();
}

function robotModesAt(theta2) {
  if (!modesTable) return null;
  const xs = modesTable.theta2;
  let j = 0;
  while (j < xs.length - 2 && xs[j + 1] < theta2) j++;
  const f = (theta2 - xs[j]) / (xs[j + 1] - xs[j]);
  return modesTable.modes.map((m) => m[j] + f * (m[j + 1] - m[j]));
}

function updateTheta2Hint() {
  const w = robotModesAt(state.theta2);
  $("theta2-hint").textContent = w ? `robot there: ${w.map((x) => `${fmt(x)} rad/s (${hz(x)} Hz)`).join(", ")}` : "";
}

async function useRobotModes() {
  try {
    const t = adapt.modesTable(await api.modes([state.theta2]));
    const ws = t.modes.map((m) => +m[0].toFixed(3));
    set({ modes: ws });
    fillControls();
    clearErrors("theta2");
  } catch (e) {
    showError("theta2", e, "theta2");
  }
}

// ---------------------------------------------------------------- jobs

function simulate(methods) {
  const s = state;
  const todo = methods.filter((m) => !comparatorUnavailable(s, m) && !sims.has(keyOf(fullReq(s, m))));
  clearErrors("simulate");
  const handles = todo.map((m) => {
    const req = fullReq(s, m);
    const label = `simulate ${METHOD_LABELS[m]}${m === s.method ? " (current)" : ""}`;
    const h = jobs.run(label, () => api.startSimulation({ design: req }));
    h.promise.then(
      (r) => {
        const a = adapt.simulation(r);
        a.id = h.id;
        a.what = `${METHOD_LABELS[m]}${FIT_METHODS.includes(m) ? ` at ρ = ${fmt(s.rho)}` : ""}, T = ${s.move_time} s`;
        sims.set(keyOf(req), a);
        afterSim();
      },
      (e) => {
        if (e.name !== "Cancelled") showError("simulate", e, "simulate");
      },
    );
    return h;
  });
  if (!todo.length) afterSim();
  return handles;
}

let simShown = null; // the simulation the charts show

function afterSim() {
  const cur = sims.get(keyOf(fullReq(state)));
  const bb = sims.get(keyOf(fullReq(state, "bang_bang")));
  const note = $("sim-note");
  if (cur && (cur !== simShown?.sim || bb !== simShown?.bb)) {
    plots.sim.draw({
      sim: cur,
      bangBang: bb && bb !== cur ? bb : null,
      torqueLimits: server.torqueLimits,
      tolerance: cur.metrics.tolerance ?? server.tolerance,
      moveTime: cur.commandEnd ?? state.move_time,
      settlingTime: cur.metrics.settling_time,
      bbSettlingTime: bb?.metrics.settling_time,
    });
    simShown = { sim: cur, bb };
  }
  if (cur) {
    lastSim = { id: cur.id };
    note.textContent = `${cur.what}${bb && bb !== cur ? " vs bang-bang (grey)" : ""}; shaded: settling tolerance; dashed: command end + t_s`;
    note.classList.remove("stale");
  } else if (simShown) {
    note.textContent = `showing ${simShown.sim.what}; press Simulate for the current design`;
    note.classList.add("stale");
  }
  $("dl-sim-csv").disabled = !lastSim;
  showSimNumbers();
  renderCompare();
}

function runSweep() {
  const s = state;
  const errs = check(s);
  for (const k of ["sweep_min", "sweep_max", "sweep_points"]) {
    // an input error, beside its field, cleared when the field is fixed
    if (errs[k]) return showError("input", { message: errs[k], field: k }, k);
  }
  clearErrors("sweep");
  const methods = FIT_METHODS.includes(s.method)
    ? [...new Set([s.method, "closed_form", "l1"])]
    : ["closed_form", "l1"];
  const body = {
    // a simulated sweep needs the trajectory at the controller rate; a plain one no samples
    design: (s.sweep_simulate ? fullReq : liveReq)(s, FIT_METHODS.includes(s.method) ? s.method : "l1"),
    rho_min: s.sweep_min,
    rho_max: s.sweep_max,
    points: s.sweep_points,
    methods,
    simulate: s.sweep_simulate,
  };
  const h = jobs.run(`ρ sweep ${methods.map((m) => METHOD_LABELS[m]).join(", ")}`, () => api.startSweep(body));
  h.promise.then(
    (r) => {
      lastSweep = {
        curves: adapt.sweep(r),
        id: h.id,
        key: sweepKey(s),
        what: `${methods.map((m) => METHOD_LABELS[m]).join(", ")} · ${s.basis === "versine" ? "V" : "RS"}, L = ${s.harmonics}, T = ${s.move_time} s, ${r.rho.length} points`,
      };
      drawSweep();
      $("dl-sweep-csv").disabled = false;
    },
    (e) => {
      if (e.name !== "Cancelled") showError("sweep", e, "sweep");
    },
  );
  return h;
}

/** What a sweep depends on: the design without ρ (and without the method's own choice). */
const sweepKey = (s) => keyOf({ ...designRequest(s, { noRho: true }), method: null });

function drawSweep() {
  if (!lastSweep) return;
  plots.sweep.draw({ curves: lastSweep.curves, y: state.sweep_y, rho: state.rho });
  sweepNote();
}

function sweepNote() {
  if (!lastSweep) return;
  const el = $("sweep-note");
  const stale = lastSweep.key !== sweepKey(state);
  el.textContent = stale ? `of another design (${lastSweep.what}): run it again` : lastSweep.what;
  el.classList.toggle("stale", stale);
}

// ---------------------------------------------------------------- downloads

async function dl(fn) {
  clearErrors("download");
  try {
    await fn();
  } catch (e) {
    showError("download", { message: e.message, field: "download" });
  }
}

// ---------------------------------------------------------------- controls ↔ state ↔ URL

let urlTimer = null;
function writeUrl() {
  clearTimeout(urlTimer);
  urlTimer = setTimeout(() => history.replaceState(null, "", `?${toQuery(state)}`), 120);
}

const DESIGN_KEYS = Object.keys(FIELDS).filter((k) => FIELDS[k].design);
/** Fields whose check depends on other fields, and those fields. */
const CHECK_DEPENDS = { max_accel: ["method", "displacement", "move_time"], sweep_max: ["sweep_min"] };

/** Applies a change to the state, then asks for what it invalidates. */
function set(patch, { live = false } = {}) {
  const prev = state;
  state = { ...state, ...patch };
  writeUrl();
  const changed = Object.keys(patch).filter((k) => keyOf(prev[k]) !== keyOf(state[k]));
  if (!changed.length) return;
  const errs = check(state);
  for (const [k, m] of Object.entries(errs)) {
    if (changed.includes(k) || CHECK_DEPENDS[k]?.some((d) => changed.includes(d))) showError("input", { message: m, field: k }, k);
  }
  clearInputErrors(errs);
  const designChanged = changed.some((k) => DESIGN_KEYS.includes(k) || k === "max_accel");
  const bad = DESIGN_KEYS.concat("max_accel").some((k) => errs[k]);
  if (designChanged || changed.includes("overlays") || changed.includes("yaxis")) {
    if (bad) {
      setStatus("fix the marked field", "error");
    } else {
      const onlyRho = changed.every((k) => k === "rho");
      redrawDesign({ live, onlyRho });
    }
  }
  if (changed.includes("rho")) plots.sweep.mark(state.rho);
  if (changed.includes("theta2")) {
    plots.modes.mark(state.theta2);
    updateTheta2Hint();
  }
  if (changed.includes("modes")) drawModes();
  if (changed.includes("sweep_y")) drawSweep();
  if (changed.includes("sens_mode") || changed.includes("sens_zeta")) sensNow();
  if (designChanged) {
    afterSim();
    sweepNote();
  }
  updateEnabled();
}

function clearInputErrors(errs) {
  for (const [slot, src] of [...shown]) {
    if (src === "input" && !errs[slot] && !(slot === "sweep" && (errs.sweep_max || errs.sweep_points))) {
      shown.delete(slot);
      $(`err-${slot}`).textContent = "";
      $(slot)?.removeAttribute("aria-invalid");
    }
  }
}

let sensTimer = null;
let compTimer = null;

/** True if no design field fails its check (a timer may fire after the user typed more). */
function designValid(s) {
  const errs = check(s);
  return !DESIGN_KEYS.concat("max_accel").some((k) => errs[k]);
}

function sensNow() {
  if (designValid(state)) sensChannel.push(state);
}

function redrawDesign({ live, onlyRho }) {
  const s = state;
  designChannel.push(s, { replace: !live });
  spectrumChannel.push(s, { replace: !live });
  clearTimeout(sensTimer);
  sensTimer = setTimeout(sensNow, onlyRho ? 150 : 0);
  if (!onlyRho) {
    clearTimeout(compTimer);
    compTimer = setTimeout(() => designValid(state) && refreshComparators(state), 60);
  }
}

function updateEnabled() {
  const fit = FIT_METHODS.includes(state.method);
  $("segments").disabled = state.basis !== "versine";
  for (const id of ["rho-slider", "rho", "rho-zero", "harmonics"]) $(id).disabled = !fit;
  $("rho-slider").disabled = !fit || state.rho === 0;
  $("max_accel").disabled = !CAPPED_METHODS.includes(state.method);
  const shaper = SHAPERS.includes(state.method);
  $("damping").disabled = !shaper;
  $("ei_tolerance").disabled = state.method !== "ei";
  $("modes-hz").textContent = state.modes.every(Number.isFinite) ? `= ${state.modes.map(hz).join(", ")} Hz` : "";
}

const sliderToRho = (v) => +(10 ** Number(v)).toPrecision(3);
const rhoToSlider = (r) => Math.max(-5, Math.min(3, Math.log10(r)));

function fillControls() {
  for (const el of document.querySelectorAll("[data-field]")) {
    const k = el.dataset.field;
    const f = FIELDS[k];
    const v = state[k];
    if (el.type === "checkbox") el.checked = !!v;
    else if (document.activeElement !== el || el.tagName === "SELECT") el.value = f.fmt ? f.fmt(v) : String(v);
  }
  for (const el of document.querySelectorAll("[data-overlay]")) el.checked = state.overlays.includes(el.dataset.overlay);
  $("rho-zero").checked = state.rho === 0;
  if (state.rho > 0) $("rho-slider").value = String(rhoToSlider(state.rho));
  $("rho-slider").setAttribute("aria-valuetext", `ρ = ${fmt(state.rho)}`);
  updateEnabled();
}

function bindControls() {
  for (const el of document.querySelectorAll("[data-field]")) {
    const k = el.dataset.field;
    const f = FIELDS[k];
    const ev = el.tagName === "SELECT" || el.type === "checkbox" ? "change" : "input";
    el.addEventListener(ev, () => {
      const v = el.type === "checkbox" ? el.checked : f.parse(el.value);
      if (k === "rho") $("rho-slider").value = String(rhoToSlider(v > 0 ? v : 1e-5));
      set({ [k]: v }, { live: k === "rho" });
      if (k === "rho") $("rho-zero").checked = v === 0;
    });
  }
  const slider = $("rho-slider");
  slider.addEventListener("input", () => {
    const rho = sliderToRho(slider.value);
    $("rho").value = String(rho);
    slider.setAttribute("aria-valuetext", `ρ = ${fmt(rho)}`);
    set({ rho }, { live: true });
  });
  $("rho-zero").addEventListener("change", (e) => {
    const rho = e.target.checked ? 0 : sliderToRho(slider.value);
    $("rho").value = String(rho);
    set({ rho });
  });
  for (const el of document.querySelectorAll("[data-overlay]")) {
    el.addEventListener("change", () => {
      const on = [...document.querySelectorAll("[data-overlay]")].filter((x) => x.checked).map((x) => x.dataset.overlay);
      set({ overlays: on });
    });
  }
  $("use-robot-modes").addEventListener("click", useRobotModes);
  $("run-sim").addEventListener("click", () => simulate([state.method, "bang_bang"]));
  $("run-sim-all").addEventListener("click", () => simulate([state.method, ...COMPARATORS]));
  $("run-sweep").addEventListener("click", runSweep);
  $("controls").addEventListener("submit", (e) => e.preventDefault());
  $("dl-profile-json").addEventListener("click", () =>
    dl(() => api.download("/api/design", "cmdshape-profile.json", { method: "POST", body: fullReq(state) })),
  );
  $("dl-profile-csv").addEventListener("click", () =>
    dl(() => api.download("/api/design?format=csv", "cmdshape-profile.csv", { method: "POST", body: fullReq(state) })),
  );
  $("dl-sweep-csv").addEventListener("click", () =>
    dl(() => api.download(api.jobResultUrl(lastSweep.id, "csv"), "cmdshape-sweep.csv")),
  );
  $("dl-sim-csv").addEventListener("click", () =>
    dl(() => api.download(api.jobResultUrl(lastSim.id, "csv"), "cmdshape-simulation.csv")),
  );
}

// ---------------------------------------------------------------- start

async function main() {
  let defaults = null;
  try {
    defaults = await api.defaults();
  } catch (e) {
    showError("defaults", { message: `cannot load the defaults: ${e.message}` });
  }
  if (defaults) {
    // GET /api/defaults (src/server/reference.rs): `robot` is RobotParams, `simulation`
    // SimulationParams.
    server = {
      gearRatio: defaults.robot.gear_ratio,
      torqueLimits: defaults.robot.torque_limit,
      tolerance: defaults.simulation.settling_tolerance,
    };
  }
  state = fromUrl(defaultState(defaults));
  plots = createPlots(
    {
      profile: $("plot-profile"),
      spectrum: $("plot-spectrum"),
      sweep: $("plot-sweep"),
      simAngles: $("plot-sim-angles"),
      simTorque: $("plot-sim-torque"),
      simLink: $("plot-sim-link"),
      simEe: $("plot-sim-ee"),
      modes: $("plot-modes"),
      sens: $("plot-sens"),
    },
    {
      pickRho: (r) => {
        const rho = +r.toPrecision(3);
        set({ rho });
        fillControls();
      },
      pickTheta2: (t) => {
        set({ theta2: +Math.max(0, Math.min(Math.PI, t)).toFixed(3) });
        fillControls();
      },
    },
  );
  jobs = new Jobs($("jobs"));
  fillControls();
  bindControls();
  writeUrl();
  renderCompare();
  const errs = check(state);
  for (const [k, m] of Object.entries(errs)) showError("input", { message: m, field: k }, k);
  redrawDesign({ live: false, onlyRho: false });
  loadModesTable();
  window.cmdshape.ready = true;
  window.cmdshape.state = () => structuredClone(state);
}

main();
