// The Robustness panel (docs/robustness.md): the uncertain robot fields (thesis Table 2.1)
// with their distributions and spreads, samples and seed; Run starts POST /api/robustness as
// a background job (the jobs list: progress, cancel) on the current design and the commands
// the comparison table shows, each simulated on every drawn robot. The result is drawn as
// each command's CDF of a_rv over the samples, its nominal a_rv dotted; the comparison table's
// "95th percentile a_rv" column reads it (p95For), greyed once the design changes.

import uPlot from "uplot";
import * as api from "./api.js";
import { fmt } from "./format.js";
import { comparedMethods, renderCompare } from "./comparison.js";
import { designValid, fullReq, jobs, keyOf, onChange, state } from "./page.js";
import { COLORS, METHOD_LABELS } from "./plots/index.js";
import { comparatorUnavailable, rangeText, within } from "./state.js";

const $ = (id) => document.getElementById(id);

/** What each kind of the robot's identified parameters is (thesis Table 2.1, docs/robustness.md). */
const KINDS = { p: "inertia (payload)", j: "inertia", c: "viscous friction", k: "joint stiffness", d: "Coulomb friction" };
/** The fields a study may draw, in the server's order: the OpenAPI schema's names of `uncertainty`. */
let FIELDS = [];
/** The distributions, in the schema's order (`Distribution`). */
let DISTRIBUTIONS = [];
/** Drawn at first: both joint stiffnesses, 10 % (docs/robustness.md's example). */
const START = { k5: ["normal", 0.1], k6: ["normal", 0.1] };
/** What Simulate runs with (simulation.js), so the nominal a_rv is the comparison's. */
const SIMULATION = { decimation: 1 };

const LIMITS = new Map(); // field → descriptor of `robustness_limits`
const SPREAD = new Map(); // distribution → {min, max, min_exclusive, reason}: its form in the schema's `Uncertainty`
const serverErrors = {}; // error slot → the server's message for the last Run (until the next)
let study = null; // {id, request, result, designs: [{method, key}], state}
let chart = null;

/** The study shown, for the downloads: {id, request, result, what}, or null. */
export const shownStudy = () => study;

/**
 * The 95th percentile a_rv of `method` in the study shown: {value} when its design is the
 * current one for that method, {value, stale} when it is of an earlier design, {why} when
 * none was run (or the method was not in it, or none of its samples simulated).
 */
export function p95For(method) {
  if (!study) return { why: "no robustness study yet: Run in the Robustness panel" };
  const i = study.designs.findIndex((d) => d.method === method);
  if (i < 0) return { why: "not in the last robustness study" };
  const d = study.result.designs[i];
  if (!d.a_rv) return { why: `none of its ${study.request.samples} samples simulated (${d.failed} failed)` };
  const current = study.designs[i].key === keyOf(fullReq(state, method));
  return current ? { value: d.a_rv.p95 } : { value: d.a_rv.p95, stale: "of an earlier design: run the study again" };
}

function buildFields(robot) {
  const rows = FIELDS.map((name) => {
    const label = KINDS[name[0]] ?? "";
    const tr = document.createElement("tr");
    tr.dataset.uncertain = name;
    const use = document.createElement("td");
    const lab = document.createElement("label");
    lab.className = "check";
    const box = document.createElement("input");
    box.type = "checkbox";
    box.id = `rob-use-${name}`;
    box.checked = name in START;
    const what = document.createElement("span");
    what.className = "unit";
    what.textContent = label;
    lab.append(box, ` ${name} `, what);
    use.append(lab);
    const nominal = document.createElement("td");
    nominal.textContent = robot && name in robot ? fmt(robot[name]) : "–";
    lab.title = `${name}: ${label}, nominal ${nominal.textContent}`;
    const dist = document.createElement("td");
    const sel = document.createElement("select");
    sel.id = `rob-dist-${name}`;
    sel.setAttribute("aria-label", `${name} distribution`);
    for (const d of DISTRIBUTIONS) sel.append(new Option(d, d));
    sel.value = START[name]?.[0] ?? "normal";
    dist.append(sel);
    const spread = document.createElement("td");
    const inp = document.createElement("input");
    inp.type = "number";
    inp.step = "any";
    inp.inputMode = "decimal";
    inp.id = `rob-spread-${name}`;
    inp.value = String(START[name]?.[1] ?? 0.1);
    const err = document.createElement("p");
    err.className = "err";
    err.id = `err-rob-${name}`;
    spread.append(inp, err);
    const sync = () => {
      tr.classList.toggle("off", !box.checked);
      const l = SPREAD.get(sel.value);
      inp.setAttribute("aria-label", `${name} spread${l ? `, ${rangeText(l)}` : ""}`);
      inp.title = l ? `${sel.value} spread: ${l.reason}` : "";
      if (l) inp.max = String(l.max);
      check();
    };
    for (const el of [box, sel, inp]) el.addEventListener(el === inp ? "input" : "change", sync);
    tr.append(use, nominal, dist, spread);
    tr.sync = sync;
    return tr;
  });
  $("rob-fields").tBodies[0].replaceChildren(...rows);
  for (const tr of rows) tr.sync();
}

/** Each field's problem, by error slot: {slot: message}; empty when the study can run. */
function problems() {
  const out = {};
  const used = FIELDS.filter((n) => $(`rob-use-${n}`)?.checked);
  if (!FIELDS.length) out["rob-uncertainty"] = "uncertainty: the fields a study may draw are not known yet (the API's schema)";
  else if (!used.length) out["rob-uncertainty"] = "uncertainty: pick at least one field to draw";
  for (const n of used) {
    const dist = $(`rob-dist-${n}`).value;
    const raw = $(`rob-spread-${n}`).value;
    const v = raw === "" ? NaN : Number(raw);
    const l = SPREAD.get(dist);
    if (!Number.isFinite(v) || (l && !within(l, v))) out[`rob-${n}`] = `uncertainty.${n}.spread${raw === "" ? "" : ` = ${raw}`}: a ${dist} spread in ${l ? rangeText(l) : "(0, ∞)"}`;
  }
  for (const k of ["samples", "seed"]) {
    const raw = $(`rob-${k}`).value;
    const v = raw === "" ? NaN : Number(raw);
    const l = LIMITS.get(k);
    if (!Number.isFinite(v) || (l && !within(l, v))) out[`rob-${k}`] = `${k}${raw === "" ? "" : ` = ${raw}`}: an integer in ${l ? rangeText(l) : "0–"}`;
  }
  if (!designValid(state)) out.why = "fix the design's fields first";
  return out;
}

/** Shows every problem beside its field and enables Run only without one. */
function check() {
  const p = problems();
  for (const el of document.querySelectorAll("#card-robustness .err")) el.textContent = p[el.id.slice(4)] ?? serverErrors[el.id] ?? "";
  for (const n of FIELDS) $(`rob-spread-${n}`)?.toggleAttribute("aria-invalid", !!p[`rob-${n}`]);
  for (const k of ["samples", "seed"]) $(`rob-${k}`).toggleAttribute("aria-invalid", !!p[`rob-${k}`]);
  const bad = Object.keys(p).length > 0;
  $("rob-run").disabled = bad;
  $("rob-why").textContent = bad ? `Fix ${Object.values(p)[0]} first` : "";
  return !bad;
}

/** The commands of the comparison table that can be designed for this move. */
const methodsOf = (s) => [s.method, ...comparedMethods(s.method)].filter((m) => !comparatorUnavailable(s, m));

function requestOf(s) {
  const uncertainty = {};
  for (const n of FIELDS) {
    if ($(`rob-use-${n}`).checked) uncertainty[n] = { distribution: $(`rob-dist-${n}`).value, spread: Number($(`rob-spread-${n}`).value) };
  }
  return {
    designs: methodsOf(s).map((m) => fullReq(s, m)),
    simulation: SIMULATION,
    uncertainty,
    samples: Number($("rob-samples").value),
    seed: Number($("rob-seed").value),
    per_sample: true,
  };
}

/** A server error beside the field it names (`uncertainty.k5.spread`, `samples`, …). */
function showServerError(e) {
  const f = String(e.field ?? "");
  const m = /^uncertainty\.([a-z0-9]+)/.exec(f);
  const slot = m && $(`err-rob-${m[1]}`) ? `err-rob-${m[1]}` : f === "samples" || f === "seed" ? `err-rob-${f}` : f.startsWith("uncertainty") ? "err-rob-uncertainty" : "err-rob";
  serverErrors[slot] = f && !String(e.message).includes(f) ? `${f}: ${e.message}` : e.message;
}

function run() {
  if (!check()) return;
  const s = state;
  const request = requestOf(s);
  const methods = methodsOf(s);
  for (const k of Object.keys(serverErrors)) delete serverErrors[k];
  check();
  $("rob-run").disabled = true;
  const h = jobs.run(`robustness: ${methods.length} commands × ${request.samples} samples`, () => api.api("/api/robustness", { method: "POST", body: request }));
  h.promise
    .then((result) => {
      const fields = Object.entries(request.uncertainty).map(([n, u]) => `${n} ${u.distribution} ${u.spread}`).join(", ");
      study = {
        id: h.id,
        request,
        result,
        state: s,
        designs: methods.map((m, i) => ({ method: m, key: keyOf(request.designs[i]) })),
        what: `${methods.length} commands (current ${METHOD_LABELS[s.method]}, T = ${s.move_time} s) × ${request.samples} samples, seed ${request.seed}; ${fields}`,
      };
      draw();
      $("dl-rob-json").disabled = false;
      $("dl-rob-csv").disabled = false;
      renderCompare();
      markStale();
    })
    .catch((e) => {
      if (e.name !== "Cancelled") showServerError(e);
    })
    .finally(() => check());
}

/** Each design's a_rv over its simulated samples, ascending (the per-sample rows). */
function samplesOf(result, n) {
  const out = Array.from({ length: n }, () => []);
  const { design, a_rv } = result.rows;
  for (let i = 0; i < design.length; i++) if (a_rv[i] !== null && Number.isFinite(a_rv[i])) out[design[i]].push(a_rv[i]);
  for (const xs of out) xs.sort((a, b) => a - b);
  return out;
}

/** The empirical CDF of every design on one x (a_rv, log), a step per sample. */
function draw() {
  const { result, designs } = study;
  const per = samplesOf(result, designs.length);
  const xs = [...new Set(per.flat())].sort((a, b) => a - b);
  const data = [xs];
  const series = [{ label: "a_rv", value: (u, v) => (v == null ? "–" : `${fmt(v, 3)} m/s²`) }];
  designs.forEach((d, i) => {
    const vals = per[i];
    let k = 0;
    data.push(
      xs.map((x) => {
        while (k < vals.length && vals[k] <= x) k++;
        return vals.length ? k / vals.length : null;
      }),
    );
    const r = result.designs[i];
    const current = i === 0;
    series.push({
      label: `${METHOD_LABELS[d.method]}${current ? " (current)" : ""}: nominal ${fmt(r.nominal.a_rv, 3)}, p95 ${r.a_rv ? fmt(r.a_rv.p95, 3) : "–"}`,
      stroke: current ? COLORS.current : COLORS[d.method],
      width: current ? 2.5 : 1.5,
      paths: uPlot.paths.stepped({ align: 1 }),
      points: { show: false },
      value: (u, v) => (v == null ? "–" : fmt(v, 3)),
    });
  });
  const el = $("plot-robustness");
  el.classList.remove("empty");
  el.replaceChildren();
  chart?.destroy();
  const nominal = result.designs.map((r) => r.nominal.a_rv);
  chart = new uPlot(
    {
      width: Math.max(280, el.clientWidth || 560),
      height: 300,
      scales: { x: { time: false, distr: 3 }, y: { range: [0, 1] } },
      axes: [{ label: "a_rv (m/s², log)" }, { label: "fraction of samples ≤ a_rv", size: 50 }],
      series,
      legend: { show: true },
      hooks: {
        draw: [
          (u) => {
            // each design's nominal a_rv: a dotted line of its colour
            const ctx = u.ctx;
            nominal.forEach((v, i) => {
              if (v === null || !(v > 0)) return;
              const x = u.valToPos(v, "x", true);
              if (x < u.bbox.left || x > u.bbox.left + u.bbox.width) return;
              ctx.save();
              ctx.strokeStyle = series[i + 1].stroke;
              ctx.lineWidth = devicePixelRatio * (i === 0 ? 2 : 1);
              ctx.setLineDash([2 * devicePixelRatio, 3 * devicePixelRatio]);
              ctx.beginPath();
              ctx.moveTo(x, u.bbox.top);
              ctx.lineTo(x, u.bbox.top + u.bbox.height);
              ctx.stroke();
              ctx.restore();
            });
          },
        ],
      },
    },
    data,
    el,
  );
  resizer.observe(el);
  const failed = result.designs.filter((r) => r.failed > 0).map((r, i) => `${METHOD_LABELS[designs[i].method]} ${r.failed}`);
  $("rob-summary").textContent =
    `${study.what}. Dotted: each command's a_rv on the nominal robot. ` +
    `Settled: ${result.designs.map((r, i) => `${METHOD_LABELS[designs[i].method]} ${r.fraction_settled === null ? "–" : `${fmt(100 * r.fraction_settled, 3)} %`}`).join(", ")}` +
    `${failed.length ? `; drawn robots out of range (failed): ${failed.join(", ")}` : ""}.`;
  const w = (window.cmdshape ??= { draws: {} });
  w.draws.robustness = { count: (w.draws.robustness?.count ?? 0) + 1, at: performance.now(), id: study.id };
}

const resizer = new ResizeObserver(() => {
  if (!chart) return;
  const w = Math.max(280, Math.floor($("plot-robustness").clientWidth));
  if (Math.abs(chart.width - w) > 1) chart.setSize({ width: w, height: chart.height });
});

/** The study's chart is greyed with the reason once the current design is not the one it ran. */
function markStale() {
  const card = $("rob-result");
  const why = study && study.designs[0].key !== keyOf(fullReq(state, study.designs[0].method)) ? "not current: of an earlier design — run the study again" : null;
  if (why) card.dataset.stale = why;
  else delete card.dataset.stale;
}

/**
 * The fields and the spread's range per distribution, from the OpenAPI schema
 * (`RobustnessRequest.uncertainty`'s property names; `Uncertainty`'s one form per
 * distribution, its `spread` bounded as the server checks it).
 */
async function fromSchema(robot) {
  try {
    const doc = await api.api("/api/openapi.json");
    const schemas = doc.components.schemas;
    FIELDS = schemas.RobustnessRequest.properties.uncertainty.propertyNames.enum;
    DISTRIBUTIONS = schemas.Distribution.enum;
    for (const form of schemas.Uncertainty.oneOf ?? []) {
      const sp = form.properties.spread;
      const min_exclusive = "exclusiveMinimum" in sp;
      SPREAD.set(form.properties.distribution.const, { min: min_exclusive ? sp.exclusiveMinimum : sp.minimum, max: sp.maximum, min_exclusive, integer: false, reason: sp.description ?? "" });
    }
  } catch (e) {
    serverErrors["err-rob"] = `cannot read the study's fields from the API's schema: ${e.message}`;
  }
  buildFields(robot);
  check();
}

export function bind(defaults) {
  for (const l of defaults?.robustness_limits?.fields ?? []) LIMITS.set(l.field, l);
  for (const el of document.querySelectorAll("[data-rob-range]")) {
    const l = LIMITS.get(el.dataset.robRange);
    if (l) el.textContent = rangeText(l);
  }
  for (const k of ["samples", "seed"]) {
    const l = LIMITS.get(k);
    $(`rob-${k}`).value = String(l?.default ?? (k === "samples" ? 200 : 0));
    if (l) (($(`rob-${k}`).min = String(l.min)), ($(`rob-${k}`).max = String(l.max)));
    $(`rob-${k}`).addEventListener("input", check);
  }
  fromSchema(defaults?.robot);
  $("rob-run").addEventListener("click", run);
  onChange((c) => {
    if (c.designChanged) markStale();
    check();
  }, { deferLive: true });
}
