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
