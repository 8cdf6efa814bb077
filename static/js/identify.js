// The Identify panel ("bring your own machine", docs/identify.md): a measured CSV (picked or
// dropped; Klipper's raw accelerometer CSV is recognised by the server) goes to
// POST /api/identify; each channel's PSD is drawn (log power against Hz) with its picked
// peaks marked and listed; "Use these modes" puts the identified modes (rad/s) into the
// design through `set`, and keeps the damping for the modal plant of Simulate. After an
// identification, POST /api/score scores every command on the measured spectrum for the
// current move (the scoring table beside the comparison).

import uPlot from "uplot";
import * as api from "./api.js";
import { fillControls } from "./controls.js";
import { clearErrors, showError } from "./errors.js";
import { fmt } from "./format.js";
import { designValid, fullReq, modesFromRecord, onChange, set, state } from "./page.js";
import { METHOD_LABELS } from "./plots/index.js";

const $ = (id) => document.getElementById(id);
const CHANNEL_COLORS = ["#1565c0", "#c62828", "#2e7d32", "#6a1b9a", "#e65100", "#00838f", "#8d6e63", "#ad1457"];

let request = null; // the identify request of the shown result
let result = null; // the shown POST /api/identify answer
let chart = null;
let scoreTimer = null;
let scoreAbort = null;

/** The identified plant {modes, damping} (rad/s, ζ) for Simulate, or null before one. */
export const identifiedPlant = () => (result && result.modes.length ? { modes: result.modes, damping: result.damping } : null);

/** The identify request for the CSV `text` with the panel's format settings. */
function requestFor(text) {
  const req = { csv: text };
  const cols = $("id-columns").value.split(",").map((c) => c.trim()).filter(Boolean);
  if (cols.length) req.columns = cols;
  const time = $("id-time").value.trim();
  if (time) req.time_column = time;
  if ($("id-units").value !== "auto") req.units = $("id-units").value;
  // a number field: its value is "" unless it holds a number, which the server checks
  if ($("id-segment").value !== "") req.welch = { segment: +$("id-segment").value };
  // a start given under "auto" means: fit from there
  const mode = $("id-decay-mode").value;
  const start = $("id-decay").value;
  if (start !== "" || mode !== "auto") {
    req.free_decay = { mode: start !== "" && mode === "auto" ? "fit" : mode };
    if (start !== "") req.free_decay.start = +start;
  }
  return req;
}

async function identify(file) {
  clearErrors("identify");
  $("id-status").textContent = `identifying ${file.name}…`;
  try {
    const req = requestFor(await file.text());
    const r = await api.api("/api/identify", { method: "POST", body: req });
    request = req;
    result = r;
    $("id-status").textContent = `${file.name}: ${r.channels.length} channel${r.channels.length > 1 ? "s" : ""}, ${fmt(r.channels[0].sample_rate)} Hz${r.sampling?.resampled ? " (resampled: uneven timestamps)" : ""}`;
    draw();
    listPeaks();
    listNotes();
    $("use-id-modes").disabled = !r.modes.length;
    $("plant").querySelector("option[value='modal']").disabled = !r.modes.length;
    score();
  } catch (e) {
    $("id-status").textContent = "";
    showError("identify", e, "identify");
  }
}

/** Every channel's PSD on one log axis; each picked peak a vertical line of its colour. */
function draw() {
  const el = $("plot-identify");
  el.classList.remove("empty");
  el.replaceChildren();
  chart?.destroy();
  const chans = result.channels;
  const data = [chans[0].psd.frequency_hz, ...chans.map((c) => c.psd.power.map((p) => (p > 0 ? p : null)))];
  const opts = {
    width: Math.max(300, el.clientWidth || 600),
    height: 260,
    scales: { x: { time: false }, y: { distr: 3 } },
    axes: [{ label: "frequency (Hz)" }, { label: "PSD ((m/s²)²/Hz)", size: 70, values: (u, splits) => splits.map((v) => (v === null ? "" : v.toExponential(0).replace("e+", "e"))) }],
    series: [{ label: "Hz" }, ...chans.map((c, i) => ({ label: c.name, stroke: CHANNEL_COLORS[i % CHANNEL_COLORS.length], width: 1.25 }))],
    legend: { show: true },
    hooks: {
      draw: [
        (u) => {
          const ctx = u.ctx;
          const labelled = new Set(); // one label per frequency, though every channel has the mode
          chans.forEach((c, i) => {
            for (const m of c.modes) {
              const x = u.valToPos(m.frequency_hz, "x", true);
              ctx.save();
              ctx.strokeStyle = CHANNEL_COLORS[i % CHANNEL_COLORS.length];
              ctx.setLineDash(m.harmonic_of ? [2, 3] : [6, 4]);
              ctx.beginPath();
              ctx.moveTo(x, u.bbox.top);
              ctx.lineTo(x, u.bbox.top + u.bbox.height);
              ctx.stroke();
              ctx.fillStyle = ctx.strokeStyle;
              ctx.font = "11px system-ui, sans-serif";
              const text = `${fmt(m.frequency_hz, 3)} Hz, ζ ${fmt(m.damping_ratio, 2)}${m.harmonic_of ? " (harmonic?)" : ""}`;
              if (!labelled.has(text)) ctx.fillText(text, x + 3, u.bbox.top + 12 + 12 * labelled.size);
              labelled.add(text);
              ctx.restore();
            }
          });
        },
      ],
    },
  };
  chart = new uPlot(opts, data, el);
  const w = (window.cmdshape ??= { draws: {} });
  w.draws.identify = { count: (w.draws.identify?.count ?? 0) + 1, at: performance.now() };
}

function cell(tr, text, cls) {
  const td = document.createElement("td");
  td.textContent = text;
  if (cls) td.className = cls;
  tr.append(td);
}

/** The answer's notes (constant channels, what the segment cannot resolve, decays fitted). */
function listNotes() {
  const items = (result.notes ?? []).map((n) => {
    const li = document.createElement("li");
    li.textContent = n;
    return li;
  });
  $("id-notes").replaceChildren(...items);
}

const DECAY_LABELS = { decay_detected: "tap decay", ringing_detected: "ringing", requested: "free decay" };

function listPeaks() {
  const rows = [];
  for (const c of result.channels) {
    for (const m of c.modes) {
      const tr = document.createElement("tr");
      if (m.harmonic_of || m.low_quality) tr.className = "harmonic";
      cell(tr, c.name);
      cell(tr, fmt(m.frequency_hz));
      cell(tr, fmt(m.omega));
      cell(tr, fmt(m.damping_ratio));
      cell(tr, fmt(m.quality));
      const flag = m.harmonic_of ? `× of ${fmt(m.harmonic_of)} Hz?` : m.low_quality ? "low quality" : "–";
      cell(tr, flag, m.harmonic_of || m.low_quality ? "na" : "");
      const windows = c.free_decay?.windows?.length ?? 0;
      cell(tr, m.damping_method === "free_decay" ? `${DECAY_LABELS[c.free_decay.verdict] ?? "free decay"}${windows > 1 ? ` (${windows} taps)` : ""}` : "PSD peak");
      rows.push(tr);
    }
  }
  if (!rows.length) {
    const tr = document.createElement("tr");
    cell(tr, "no peak in the band", "na");
    rows.push(tr);
  }
  $("id-peaks").querySelector("tbody").replaceChildren(...rows);
  $("id-modes").textContent = result.modes.length
    ? `modes: ${result.modes.map((w, i) => `${fmt(w)} rad/s (ζ ${fmt(result.damping[i])})`).join(", ")}; harmonics and low-quality peaks left out`
    : "no modes identified";
}

/**
 * The move time proposed for identified modes: two periods of the slowest, two significant
 * digits (a printer's 40 Hz frame gives 0.05 s; the thesis' 2 s move is 1.2 periods of its
 * 0.6 Hz first mode). The move must last long enough for a shaped command to cancel the
 * slowest mode; much longer and every command scores 0 % on the record.
 */
export const proposedMoveTime = (modes) => +(2 / (Math.min(...modes) / (2 * Math.PI))).toPrecision(2);

let proposedTime = null;

/** The identified modes into the design (URL and charts follow), rounded to 4 digits; says what changed and proposes a move time on the machine's scale. */
function useModes() {
  if (!result?.modes.length) return;
  const before = state.modes.slice();
  const modes = result.modes.map((w) => +w.toPrecision(4));
  modesFromRecord(modes);
  set({ modes });
  fillControls();
  proposedTime = proposedMoveTime(modes);
  const hz = (ws) => ws.map((w) => `${fmt(w)} rad/s (${fmt(w / (2 * Math.PI), 3)} Hz)`).join(", ");
  const periods = (state.move_time * Math.min(...modes)) / (2 * Math.PI);
  $("id-modes").textContent =
    `design modes: ${hz(before)} → ${hz(modes)}. The move (T = ${fmt(state.move_time)} s) lasts ${fmt(periods, 3)} periods of the slowest mode; ` +
    `two periods, T = ${fmt(proposedTime)} s, is the machine's scale.`;
  const b = $("use-id-time");
  b.hidden = proposedTime === state.move_time;
  b.textContent = `Use T = ${fmt(proposedTime)} s`;
}

function useTime() {
  if (proposedTime === null) return;
  set({ move_time: proposedTime });
  fillControls();
  $("use-id-time").hidden = true;
  $("id-modes").textContent += ` Move time set to ${fmt(proposedTime)} s.`;
}

/** Scores every command on the identified spectrum for the current move (debounced). */
function score() {
  clearTimeout(scoreTimer);
  if (!request) return;
  scoreTimer = setTimeout(async () => {
    if (!designValid(state)) return;
    scoreAbort?.abort();
    scoreAbort = new AbortController();
    clearErrors("score");
    try {
      const r = await api.api("/api/score", { method: "POST", body: { identify: request, design: fullReq(state) }, signal: scoreAbort.signal });
      renderScore(r);
    } catch (e) {
      if (e.name !== "AbortError") showError("score", e, "score");
    }
  }, 250);
}

/** The rows of a POST /api/score answer (src/identify/score.rs); `recommended` is a row. */
function renderScore(r) {
  const rec = r.recommended?.method ?? null;
  const rows = r.rows.map((row) => {
    const tr = document.createElement("tr");
    if (row.method === rec) tr.className = "current";
    cell(tr, `${METHOD_LABELS[row.method] ?? row.method}${row.method === rec ? " ★ recommended" : ""}`);
    cell(tr, fmt(row.remaining_vibration_percent));
    cell(tr, fmt(row.duration));
    cell(tr, fmt(row.peak_acceleration));
    return tr;
  });
  $("score").querySelector("tbody").replaceChildren(...rows);
  const skipped = (r.skipped ?? []).map((x) => METHOD_LABELS[x.method] ?? x.method);
  $("score-note").textContent =
    `${rec ? `recommended: ${METHOD_LABELS[rec] ?? rec}` : "no command within the caps"}${skipped.length ? `; not designable for this move: ${skipped.join(", ")}` : ""}`;
}

export function bind() {
  const input = $("id-file");
  input.addEventListener("change", () => input.files[0] && identify(input.files[0]));
  $("id-run").addEventListener("click", () => input.files[0] && identify(input.files[0]));
  $("id-decay-mode").addEventListener("change", () => input.files[0] && identify(input.files[0]));
  $("use-id-modes").addEventListener("click", useModes);
  $("use-id-time").addEventListener("click", useTime);
  const card = $("card-identify");
  card.addEventListener("dragover", (e) => {
    e.preventDefault();
    card.classList.add("dropping");
  });
  card.addEventListener("dragleave", () => card.classList.remove("dropping"));
  card.addEventListener("drop", (e) => {
    e.preventDefault();
    card.classList.remove("dropping");
    const f = e.dataTransfer?.files[0];
    if (f) identify(f);
  });
  onChange((c) => {
    if (c.designChanged && !c.bad && !c.live) score();
  }, { deferLive: true });
}

