// The Calibrate panel (docs/calibrate.md): Klipper's CSV of each axis, picked or dropped, goes
// to POST /api/calibrate — a resonance CSV or Klipper's calibration_data CSV as `psd_csv`, a
// raw accelerometer record (`#time,accel_x,…`) as `record` — and the answer is drawn as
// Klipper draws it: the PSD's X, Y, Z and their sum against Hz (0 to max_frequency_hz), each
// shaper's response (0–1) on a second axis, the recommended one bold; then the per-shaper
// table (the custom shaper's row and its RepRapFirmware line included) and "Copy
// printer.cfg", the [input_shaper] lines of both axes.

import uPlot from "uplot";
import * as api from "./api.js";
import { clearErrors, showError } from "./errors.js";
import { fmt } from "./format.js";
import { rangeText, within } from "./state.js";

const $ = (id) => document.getElementById(id);
const AXES = ["x", "y"];
const PSD_SERIES = [
  ["psd_x", "X", "#e53935"],
  ["psd_y", "Y", "#43a047"],
  ["psd_z", "Z", "#1e88e5"],
  ["psd_xyz", "X+Y+Z", "#6a1b9a"],
];
const SHAPER_COLORS = { zv: "#ef6c00", mzv: "#00897b", zvd: "#8d6e63", ei: "#c2185b", "2hump_ei": "#5e35b1", "3hump_ei": "#546e7a", custom: "#212121" };
/** The request's options the panel sets, each checked against `calibrate_limits`. */
const OPTIONS = ["max_frequency_hz", "scv"];

const LIMITS = new Map(); // field → descriptor of GET /api/defaults `calibrate_limits`
const shown = { x: null, y: null }; // axis → {file, result}
const charts = { x: null, y: null };
/** Each chart follows its column's width (a window resized, a phone turned). */
const resizer = new ResizeObserver((entries) => {
  for (const e of entries) {
    const axis = e.target.id.slice(-1);
    const u = charts[axis];
    const w = Math.max(280, Math.floor(e.contentRect.width));
    if (u && Math.abs(u.width - w) > 1) u.setSize({ width: w, height: u.height });
  }
});

/** A raw accelerometer record (Klipper's `#time,accel_x,…`) rather than a PSD CSV. */
function isRecord(text) {
  const first = text.split(/\r?\n/).find((l) => l.trim() !== "" && !l.startsWith("##")) ?? "";
  return /^#?\s*time\s*,/i.test(first) || /\baccel_x\b/i.test(first);
}

/** The panel's options, or the first one out of range: {error: {field, message}}. */
function options() {
  const out = {};
  for (const k of OPTIONS) {
    const raw = $(`cal-${k}`).value;
    if (raw === "") {
      if ($(`cal-${k}`).validity.badInput) return { error: { field: k, message: `${k}: not a number` } };
      continue;
    }
    const v = Number(raw);
    const l = LIMITS.get(k);
    if (l && !within(l, v)) return { error: { field: k, message: `${k} = ${raw} is out of range: expected ${rangeText(l)}${l.unit ? ` ${l.unit}` : ""}` } };
    out[k] = v;
  }
  return { options: out };
}

/** The envelope's message, naming its field when the message does not already. */
const withField = (e) => (e.field && !String(e.message).includes(e.field) ? `${e.field}: ${e.message}` : e.message);

async function calibrate(axis, file) {
  clearErrors(`cal-${axis}`);
  clearErrors("cal-options");
  const opts = options();
  if (opts.error) {
    $(`cal-status-${axis}`).textContent = `${file.name}: not sent — fix the options above`;
    showError("cal-options", opts.error, "cal-options");
    $(`cal-${opts.error.field}`).setAttribute("aria-invalid", "true");
    return;
  }
  for (const k of OPTIONS) $(`cal-${k}`).removeAttribute("aria-invalid");
  const status = $(`cal-status-${axis}`);
  status.textContent = `calibrating ${file.name}…`;
  try {
    const text = await file.text();
    const source = isRecord(text) ? { record: { csv: text } } : { psd_csv: text };
    const result = await api.api("/api/calibrate", { method: "POST", body: { ...source, axis, custom: true, ...opts.options } });
    // the chart spans 0 to the request's max_frequency_hz, as Klipper's (a record's PSD may end below it, at its Nyquist frequency)
    const maxHz = opts.options.max_frequency_hz ?? LIMITS.get("max_frequency_hz")?.default ?? Math.max(...result.psd.frequency_hz);
    shown[axis] = { file, result, maxHz };
    const src = result.psd.source ? `, ${String(result.psd.source).replaceAll("_", " ")}` : "";
    status.textContent = `${file.name}${src}: recommended ${result.recommended.name} @ ${fmt(result.recommended.frequency_hz)} Hz`;
    draw(axis);
    table(axis);
    config();
  } catch (e) {
    status.textContent = `${file.name}: not calibrated`;
    forget(axis);
    const field = OPTIONS.includes(e.field) ? "cal-options" : `cal-${axis}`;
    showError(field, { message: withField(e) }, field);
  }
}

/** The axis shows no result (its last file failed): no chart, no rows, no printer.cfg lines. */
function forget(axis) {
  shown[axis] = null;
  charts[axis]?.destroy();
  charts[axis] = null;
  const el = $(`plot-cal-${axis}`);
  el.classList.add("empty");
  const p = document.createElement("p");
  p.className = "placeholder";
  p.textContent = "no result for this axis: its file was refused (the reason is above)";
  el.replaceChildren(p);
  $(`cal-table-${axis}`).tBodies[0].replaceChildren();
  $(`cal-firmware-${axis}`).textContent = "";
  config();
}

/** Linear interpolation of (xs, ys) at x (a response on other bins than the PSD's). */
function at(xs, ys, x) {
  if (x <= xs[0]) return ys[0];
  for (let i = 1; i < xs.length; i++) if (x <= xs[i]) return ys[i - 1] + ((ys[i] - ys[i - 1]) * (x - xs[i - 1])) / (xs[i] - xs[i - 1]);
  return ys[ys.length - 1];
}

/** The PSD channels (left axis) and each shaper's response (right axis, 0–1), as Klipper's graph. */
function draw(axis) {
  const { result, maxHz } = shown[axis];
  const el = $(`plot-cal-${axis}`);
  el.classList.remove("empty");
  el.replaceChildren();
  charts[axis]?.destroy();
  const f = result.psd.frequency_hz;
  const rec = result.recommended.name;
  const series = [{ label: "Hz", value: (u, v) => (v == null ? "–" : `${fmt(v)} Hz`) }];
  const data = [f];
  for (const [key, label, color] of PSD_SERIES) {
    if (!result.psd[key]) continue;
    series.push({ label, stroke: color, width: key === "psd_xyz" ? 2 : 1.25, scale: "psd", value: (u, v) => fmt(v, 3) });
    data.push(result.psd[key]);
  }
  for (const s of result.shapers) {
    const r = s.response;
    const label = `${s.name}${s.frequency_hz !== null ? ` (${fmt(s.frequency_hz)} Hz)` : ""}${s.name === rec ? " ★ recommended" : ""}`;
    series.push({ label, stroke: SHAPER_COLORS[s.name] ?? "#777", width: s.name === rec ? 3 : 1.25, dash: s.name === rec ? [] : [5, 3], scale: "shaper", value: (u, v) => fmt(v, 3) });
    data.push(r.frequency_hz.length === f.length && r.frequency_hz.every((x, i) => x === f[i]) ? r.value : f.map((x) => at(r.frequency_hz, r.value, x)));
  }
  const opts = {
    width: Math.max(280, el.clientWidth || 560),
    height: 280,
    scales: { x: { time: false, range: [0, maxHz] }, psd: { range: (u, min, max) => [0, max > 0 ? max * 1.05 : 1] }, shaper: { range: [0, 1] } },
    axes: [
      { label: "frequency (Hz)" },
      { scale: "psd", label: "power spectral density", size: 56, values: (u, splits) => splits.map((v) => fmt(v, 3)) },
      { scale: "shaper", side: 1, label: "shaper response (0–1)", grid: { show: false }, size: 50 },
    ],
    series,
    legend: { show: true },
  };
  charts[axis] = new uPlot(opts, data, el);
  resizer.observe(el);
  charts[axis].root.dataset.recommended = rec;
  const w = (window.cmdshape ??= { draws: {} });
  w.draws[`calibrate_${axis}`] = { count: (w.draws[`calibrate_${axis}`]?.count ?? 0) + 1, at: performance.now() };
}

function cell(tr, text) {
  const td = document.createElement("td");
  td.textContent = text;
  tr.append(td);
}

/** One row per shaper, the recommended one marked; the custom shaper's firmware line below. */
function table(axis) {
  const { result } = shown[axis];
  const rec = result.recommended.name;
  const rows = result.shapers.map((s) => {
    const tr = document.createElement("tr");
    tr.dataset.shaper = s.name;
    if (s.name === rec) tr.className = "current";
    cell(tr, `${s.name}${s.name === rec ? " ★ recommended" : ""}`);
    // Klipper's precision: vibrations to 0.01 %, smoothing to 0.001 mm
    cell(tr, s.frequency_hz === null ? "–" : fmt(s.frequency_hz));
    cell(tr, s.vibrations_percent.toFixed(2));
    cell(tr, s.smoothing.toFixed(3));
    cell(tr, s.max_accel === null ? "none" : String(Math.round(s.max_accel)));
    tr.cells[1].dataset.value = String(s.frequency_hz);
    return tr;
  });
  $(`cal-table-${axis}`).tBodies[0].replaceChildren(...rows);
  const custom = result.shapers.find((s) => s.name === "custom");
  const fw = $(`cal-firmware-${axis}`);
  fw.textContent = custom?.reprapfirmware
    ? `custom shaper (${custom.impulses.amplitudes.length} impulses), RepRapFirmware: ${custom.reprapfirmware}`
    : "";
}

/** printer.cfg's [input_shaper] section of every calibrated axis, from each answer's `config`. */
function configText() {
  const lines = ["[input_shaper]"];
  for (const axis of AXES) {
    const r = shown[axis]?.result;
    if (!r) continue;
    for (const l of r.config.split(/\r?\n/)) if (l.trim() && !l.trim().startsWith("[")) lines.push(l.trim());
  }
  return `${lines.join("\n")}\n`;
}

function config() {
  const done = AXES.filter((a) => shown[a]);
  const ta = $("cal-cfg");
  ta.value = configText();
  ta.hidden = !done.length;
  $("cal-copy").disabled = !done.length;
  const missing = AXES.filter((a) => !shown[a]).map((a) => a.toUpperCase());
  $("cal-copy-note").textContent = missing.length ? `axis ${missing.join(", ")} not calibrated yet: the lines hold ${done.map((a) => a.toUpperCase()).join(", ")} only` : "both axes";
}

async function copyConfig() {
  const text = configText();
  const note = $("cal-copy-note");
  try {
    await navigator.clipboard.writeText(text);
    note.textContent = "copied to the clipboard: paste it into printer.cfg";
  } catch {
    // no clipboard permission: the lines selected in their field, for Ctrl+C
    const ta = $("cal-cfg");
    ta.hidden = false;
    ta.focus();
    ta.select();
    note.textContent = "the clipboard is not available here: the lines are selected, press Ctrl+C";
  }
}

export function bind(defaults) {
  for (const l of defaults?.calibrate_limits?.fields ?? []) LIMITS.set(l.field, l);
  for (const el of document.querySelectorAll("[data-cal-range]")) {
    const l = LIMITS.get(el.dataset.calRange);
    if (l) el.textContent = rangeText(l);
  }
  for (const k of OPTIONS) {
    const l = LIMITS.get(k);
    if (l) {
      $(`cal-${k}`).min = String(l.min);
      $(`cal-${k}`).max = String(l.max);
      if (l.default !== null) $(`cal-${k}`).placeholder = String(l.default);
    }
  }
  for (const axis of AXES) {
    const input = $(`cal-file-${axis}`);
    input.addEventListener("change", () => input.files[0] && calibrate(axis, input.files[0]));
    const zone = $(`cal-${axis}`);
    zone.addEventListener("dragover", (e) => {
      e.preventDefault();
      zone.classList.add("dropping");
    });
    zone.addEventListener("dragleave", () => zone.classList.remove("dropping"));
    zone.addEventListener("drop", (e) => {
      e.preventDefault();
      zone.classList.remove("dropping");
      const f = e.dataTransfer?.files[0];
      if (f) calibrate(axis, f);
    });
  }
  $("cal-run").addEventListener("click", () => {
    const files = AXES.map((axis) => [axis, $(`cal-file-${axis}`).files[0] ?? shown[axis]?.file]).filter(([, f]) => f);
    if (!files.length) $("cal-status").textContent = "pick a CSV for an axis first: there is nothing to calibrate again";
    for (const [axis, f] of files) calibrate(axis, f);
  });
  $("cal-copy").addEventListener("click", copyConfig);
}
