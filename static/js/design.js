// The live design: the profile and spectrum charts and the numbers of the current design,
// redrawn on every change of a design field (live while ρ moves), and the comparators and
// the sensitivity asked for after them.

import * as adapt from "./adapt.js";
import { refreshComparators, updateCompareCurrent } from "./comparison.js";
import { clearErrors, setStatus, showError } from "./errors.js";
import { fmt, hz } from "./format.js";
import { showNumbers } from "./numbers.js";
import { designValid, liveReq, onChange, plots, state } from "./page.js";
import { channel, designCached, spectrumCached } from "./requests.js";
import { sensSoon } from "./sensitivity.js";
import * as stale from "./stale.js";

const $ = (id) => document.getElementById(id);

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
    plots.profile.draw({ current: cur, overlays: ov, yaxis: s.yaxis, moveTime: s.move_time, seq, rho: s.rho });
    showNumbers(cur);
    updateCompareCurrent(cur, s);
    stale.drawn("design", s);
    if (designValid(state)) setStatus(`design ${fmt(cur.solver?.time_ms, 3)} ms · round trip ${fmt(ms, 3)} ms`);
  },
  (e, s) => {
    showError("design", e, "method");
    setStatus("design failed", "error");
    stale.failed("design", s, e);
  },
);

const spectrumChannel = channel(
  async (s, signal) => adapt.spectrum(await spectrumCached(liveReq(s, s.method), signal)),
  (sp, s, { seq }) => {
    clearErrors("spectrum");
    plots.spectrum.draw({ current: sp, windows: sp.windows, seq, rho: s.rho });
    showTroughs(sp);
    stale.drawn("spectrum", s);
  },
  (e, s) => {
    showError("spectrum", e, "method");
    stale.failed("spectrum", s, e);
  },
);

/**
 * Each window's attenuation: the mean |A| over the window against the bang-bang's (dB,
 * src/shaping/spectrum.rs `depth_db`), and where in the window |A| is smallest — often at
 * one of its edges, which the text then says.
 */
function showTroughs(sp) {
  const el = $("troughs");
  const tr = sp.troughs ?? [];
  const where = (t) => {
    const near = (a, b) => Math.abs(a - b) <= 1e-3 * b;
    if (near(t.omega, t.high)) return "at its upper edge";
    if (near(t.omega, t.low)) return "at its lower edge";
    return `at ${fmt(t.omega)} rad/s (${hz(t.omega)} Hz)`;
  };
  el.textContent = tr
    .map(
      (t, i) =>
        `window ${i + 1}, ${fmt(t.low)}–${fmt(t.high)} rad/s around ω${i + 1} = ${fmt(t.mode)}: mean ${fmt(t.depth_db, 3)} dB vs bang-bang, least |A| ${where(t)}`,
    )
    .join(" · ");
}

let compTimer = null;

/** Asks for the current design (live: keep the request in flight), then the rest. */
export function redrawDesign({ live, onlyRho }) {
  const s = state;
  designChannel.push(s, { replace: !live });
  spectrumChannel.push(s, { replace: !live });
  sensSoon(onlyRho ? 150 : 0);
  if (!onlyRho) {
    clearTimeout(compTimer);
    compTimer = setTimeout(() => designValid(state) && refreshComparators(state), 60);
  }
}

export function bind() {
  onChange((c) => {
    if (!c.designChanged && !c.has("overlays", "yaxis")) return;
    if (c.bad) setStatus("fix the marked field", "error");
    else redrawDesign({ live: c.live, onlyRho: c.changed.every((k) => k === "rho") });
  });
}
