// The downloads panel. Every file carries its provenance — the page's URL (the whole state),
// the request that made it and, for a simulation, the robot, controller and simulation
// settings — as a `#` comment header in a CSV and a `provenance` member in JSON; and every
// name says what it holds: cmdshape-<what>-<method>[-rho<ρ>].<ext>. The profile comes at
// the 2 kHz controller rate; the simulation CSV at the controller rate too, the bang-bang's
// columns beside the design's when it was simulated. Charts save as PNG and the numbers
// panel copies as text.

import * as api from "./api.js";
import { clearErrors, showError } from "./errors.js";
import { fullReq, server, state } from "./page.js";
import { FIT_METHODS } from "./state.js";
import { shownOptimisation } from "./optimize.js";
import { shownStudy } from "./robustness.js";
import { shownModal, shownSimulation } from "./simulation.js";
import { shownSweep } from "./sweep.js";

const $ = (id) => document.getElementById(id);

async function dl(fn) {
  clearErrors("download");
  try {
    await fn();
  } catch (e) {
    showError("download", { message: e.message, field: "download" });
  }
}

const VERSION = () => document.querySelector(".version")?.textContent.trim() ?? "";

/** `cmdshape-<what>-<method>[-rho<ρ>]`: ρ only where the method uses it. */
function fileName(what, s, ext, method = s.method) {
  const rho = FIT_METHODS.includes(method) ? `-rho${s.rho}` : "";
  return `cmdshape-${what}-${method}${rho}.${ext}`;
}

/** The provenance of a download: what made it, as data. */
function provenance(what, request, extra = {}) {
  return {
    what,
    cmdshape: VERSION(),
    page: location.href,
    downloaded: new Date().toISOString(),
    request,
    ...extra,
  };
}

/** The provenance as `#` comment lines (one member a line, values as JSON). */
function header(p) {
  return Object.entries(p)
    .map(([k, v]) => `# ${k}: ${typeof v === "string" ? v : JSON.stringify(v)}\n`)
    .join("");
}

/** CSV text of named columns (numbers in JS's shortest round-trip form, as the server's). */
function csvText(columns) {
  const names = Object.keys(columns);
  const cols = Object.values(columns);
  const rows = cols[0].length;
  const out = [names.join(",")];
  for (let i = 0; i < rows; i++) out.push(cols.map((c) => (c[i] === null || c[i] === undefined ? "" : String(c[i]))).join(","));
  return `${out.join("\n")}\n`;
}

/** The server's simulation CSV columns (src/server/simulate.rs) of one series. */
function simulationColumns(series, prefix = "") {
  const cols = { [`${prefix}time_s`]: series.t };
  for (const [name, key, unit] of [
    ["motor{}_desired", "motor_desired", "rad"],
    ["motor{}_actual", "motor_actual", "rad"],
    ["motor{}_torque", "motor_torque", "nm"],
    ["link{}_angle", "link_angle", "rad"],
    ["link{}_acceleration", "link_acceleration", "rad_s2"],
  ]) {
    series[key].forEach((c, i) => (cols[`${prefix}${name.replace("{}", i + 1)}_${unit}`] = c));
  }
  cols[`${prefix}end_effector_acceleration_m_s2`] = series.end_effector_acceleration;
  cols[`${prefix}end_effector_acceleration_exact_m_s2`] = series.end_effector_acceleration_exact;
  return cols;
}

async function profileJson() {
  const req = fullReq(state);
  const r = await api.api("/api/design", { method: "POST", body: req });
  const body = { ...r, provenance: provenance("the design of POST /api/design", req) };
  api.save(fileName("profile", state, "json"), JSON.stringify(body), "application/json");
}

async function profileCsv() {
  const req = fullReq(state);
  const text = await api.fetchText("/api/design?format=csv", { method: "POST", body: req });
  api.save(fileName("profile", state, "csv"), header(provenance("the design of POST /api/design, at the 2 kHz controller rate", req)) + text);
}

/** The optimisation's result (POST /api/optimize), with what it was run with. */
function optimisedJson() {
  const o = shownOptimisation();
  const settings = { robot: server.robot, controller: server.controller, simulation: server.simulation };
  const body = { ...o.raw, provenance: provenance(`the optimisation of POST /api/optimize (${o.what})`, o.request, settings) };
  api.save(fileName("optimised", o.state, "json"), JSON.stringify(body), "application/json");
}

/** The optimised command's profile at the 2 kHz controller rate: its `request` designed again. */
async function optimisedCsv() {
  const o = shownOptimisation();
  const text = await api.fetchText("/api/design?format=csv", { method: "POST", body: o.raw.request });
  const p = provenance(`the optimised command of POST /api/optimize (${o.what}; job ${o.id}), its request designed by POST /api/design, at the 2 kHz controller rate`, o.raw.request, {
    optimisation: o.request,
    metrics: o.raw.metrics,
  });
  api.save(fileName("optimised-profile", o.state, "csv"), header(p) + text);
}

async function sweepCsv() {
  const sw = shownSweep();
  const text = await api.fetchText(api.jobResultUrl(sw.id, "csv"));
  const name = `cmdshape-sweep-${sw.request.design.method}-rho${sw.request.rho_min}-${sw.request.rho_max}.csv`;
  const sim = sw.request.simulate ? { robot: server.robot, controller: server.controller, simulation: server.simulation } : {};
  api.save(name, header(provenance(`the ρ sweep of POST /api/sweep (${sw.what})`, sw.request, sim)) + text);
}

/** What a simulation was run with: the robot, controller and simulation settings. */
const simulationSettings = (sim) => ({
  robot: server.robot,
  controller: server.controller,
  simulation: { ...server.simulation, ...sim.request.simulation },
});

/** The modal-plant result when the plant is modal and one is shown (docs/identify.md §4). */
const modalDownload = () => ($("plant").value === "modal" || !shownSimulation() ? shownModal() : null);

function simulationJson() {
  const modal = modalDownload();
  if (modal) {
    const body = { ...modal.raw, provenance: provenance(`the modal-plant simulation of POST /api/simulate (${modal.what})`, modal.request) };
    api.save(fileName("simulation-modal", modal.state, "json", modal.method), JSON.stringify(body), "application/json");
    return;
  }
  const { sim } = shownSimulation();
  const body = { ...sim.raw, provenance: provenance(`the simulation of POST /api/simulate (${sim.what})`, sim.request, simulationSettings(sim)) };
  api.save(fileName("simulation", sim.state, "json", sim.method), JSON.stringify(body), "application/json");
}

function simulationCsv() {
  const modal = modalDownload();
  if (modal) {
    const { t, command_acceleration, acceleration } = modal.raw.series;
    const text = header(provenance(`the modal-plant simulation of POST /api/simulate (${modal.what}), every control sample`, modal.request, { metrics: modal.raw.metrics })) + csvText({ t_s: t, command_acceleration, acceleration });
    api.save(fileName("simulation-modal", modal.state, "csv", modal.method), text);
    return;
  }
  const { sim, bb } = shownSimulation();
  const cols = simulationColumns(sim.series);
  if (bb) {
    if (bb.series.t.length !== sim.series.t.length) throw new Error("the bang-bang's simulation has another time grid; simulate both again");
    const more = simulationColumns(bb.series, "bang_bang_");
    delete more.bang_bang_time_s; // the same time column
    Object.assign(cols, more);
  }
  const settings = { ...simulationSettings(sim), metrics: sim.raw.metrics };
  if (bb) Object.assign(settings, { bang_bang_request: bb.request, bang_bang_metrics: bb.raw.metrics });
  const text = header(provenance(`the simulation of POST /api/simulate (${sim.what}), every control sample`, sim.request, settings)) + csvText(cols);
  api.save(fileName("simulation", sim.state, "csv", sim.method), text);
}

/** `cmdshape-robustness-<method>[-rho<ρ>]-<samples>samples-seed<seed>`: the current design's name. */
const studyName = (st, ext) => fileName(`robustness-${st.request.samples}samples-seed${st.request.seed}`, st.state, ext);

/** The study's result as the server gave it; its `provenance` (draw rule, request as run) gains the page's. */
function robustnessJson() {
  const st = shownStudy();
  const body = { ...st.result, provenance: { ...provenance(`the robustness study of POST /api/robustness (${st.what})`, st.request), ...st.result.provenance } };
  api.save(studyName(st, "json"), JSON.stringify(body), "application/json");
}

/** The per-sample table (the job's CSV: one row per sample and design) under the provenance. */
async function robustnessCsv() {
  const st = shownStudy();
  const text = await api.fetchText(api.jobResultUrl(st.id, "csv"));
  const p = provenance(`the robustness study of POST /api/robustness (${st.what}), one row per (sample, design)`, st.request, {
    robot: server.robot,
    controller: server.controller,
    simulation: { ...server.simulation, ...st.request.simulation },
    draw: st.result.provenance.rng,
    percentile: st.result.provenance.percentile,
  });
  api.save(studyName(st, "csv"), header(p) + text);
}

/** One PNG of every chart canvas in `card`, stacked as laid out, under the card's title. */
function savePng(card) {
  const canvases = [...card.querySelectorAll(".plot canvas")];
  if (!canvases.length) throw new Error("nothing drawn in this chart yet");
  const box = card.getBoundingClientRect();
  const dpr = devicePixelRatio;
  const out = document.createElement("canvas");
  out.width = Math.ceil(box.width * dpr);
  out.height = Math.ceil(box.height * dpr);
  const ctx = out.getContext("2d");
  ctx.fillStyle = "#fff";
  ctx.fillRect(0, 0, out.width, out.height);
  ctx.fillStyle = "#1d1f23";
  ctx.font = `600 ${13 * dpr}px system-ui, sans-serif`;
  const title = card.querySelector("h2")?.textContent ?? "";
  const note = card.querySelector(".note")?.textContent ?? "";
  ctx.fillText(`${title}${note ? ` — ${note}` : ""}`, 10 * dpr, 18 * dpr);
  for (const c of canvases) {
    const r = c.getBoundingClientRect();
    ctx.drawImage(c, (r.left - box.left) * dpr, (r.top - box.top) * dpr, r.width * dpr, r.height * dpr);
  }
  const what = card.dataset.chart;
  out.toBlob((blob) => {
    const url = URL.createObjectURL(blob);
    const a = document.createElement("a");
    a.href = url;
    // a printer's calibration is of its files, not of the design
    a.download = what === "calibrate" ? "cmdshape-calibrate.png" : fileName(what, state, "png");
    document.body.append(a);
    a.click();
    a.remove();
    setTimeout(() => URL.revokeObjectURL(url), 10_000);
  }, "image/png");
}

/** The numbers panel as text, one figure a line, with the page's URL (its design). */
function numbersText() {
  const lines = [...document.querySelectorAll("#numbers .num")].map((n) => {
    const k = n.querySelector(".k").textContent.replace(/\s+/g, " ").trim();
    const v = n.querySelector(".v").textContent.replace(/\s+/g, " ").trim();
    return `${k}: ${v}`;
  });
  return `${lines.join("\n")}\n# ${location.href}\n`;
}

async function copyNumbers() {
  const text = numbersText();
  try {
    await navigator.clipboard.writeText(text);
  } catch {
    // no clipboard permission: the text selected in a field, for Ctrl+C
    const ta = document.createElement("textarea");
    ta.value = text;
    document.body.append(ta);
    ta.select();
    document.execCommand("copy");
    ta.remove();
  }
  $("copy-numbers").textContent = "Copied";
  setTimeout(() => ($("copy-numbers").textContent = "Copy numbers"), 1500);
}

export function bind() {
  for (const card of document.querySelectorAll("figure.card[data-chart]")) {
    const b = document.createElement("button");
    b.type = "button";
    b.className = "png";
    b.textContent = "PNG";
    b.title = "Save this chart as a PNG";
    b.setAttribute("aria-label", `Save the ${card.querySelector("h2")?.textContent ?? ""} chart as PNG`);
    b.addEventListener("click", () => dl(async () => savePng(card)));
    (card.querySelector("figcaption .opts") ?? card.querySelector("figcaption")).append(b);
  }
  $("copy-numbers").addEventListener("click", () => dl(copyNumbers));
  $("dl-profile-json").addEventListener("click", () => dl(profileJson));
  $("dl-profile-csv").addEventListener("click", () => dl(profileCsv));
  $("dl-opt-json").addEventListener("click", () => dl(optimisedJson));
  $("dl-opt-csv").addEventListener("click", () => dl(optimisedCsv));
  $("dl-sweep-csv").addEventListener("click", () => dl(sweepCsv));
  $("dl-sim-csv").addEventListener("click", () => dl(simulationCsv));
  $("dl-sim-json").addEventListener("click", () => dl(simulationJson));
  $("dl-rob-json").addEventListener("click", () => dl(robustnessJson));
  $("dl-rob-csv").addEventListener("click", () => dl(robustnessCsv));
}
