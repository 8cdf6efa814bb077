// The sensitivity panel: the residual vibration against ω/ω_design of the current design
// (asked once its step is drawn, `follow`) beside every input shaper the server has (ZV, ZVD,
// EI, MZV, the hump EIs: GET /api/defaults `methods`; asked once per move and modes, they do
// not change with ρ), for the chosen mode and damping.

import * as adapt from "./adapt.js";
import { clearErrors, showError } from "./errors.js";
import { fmt } from "./format.js";
import { comparatorReq, hzFirst, keyOf, liveReq, onChange, plots, state } from "./page.js";
import { COLORS, METHOD_LABELS } from "./plots/index.js";
import { channel, sensitivityCached } from "./requests.js";
import * as stale from "./stale.js";
import { SHAPER_METHODS, comparatorUnavailable } from "./state.js";

const $ = (id) => document.getElementById(id);

/** The sensitivity the panel offers: ω/ω_design up to 1.5, these damping ratios. */
const SENS_OPTIONS = { ratio_max: 1.5, damping: [0, 0.05, 0.1] };

// one shaper the server refuses leaves that shaper out, not the chart
const shaperChannel = channel(
  async ({ s }) =>
    Promise.all(
      SHAPER_METHODS.map((m) =>
        comparatorUnavailable(s, m)
          ? null
          : sensitivityCached(comparatorReq(s, m), undefined, SENS_OPTIONS).then(adapt.sensitivity, () => null),
      ),
    ),
  (shapers, { s, current }) => {
    clearErrors("sensitivity");
    last = { s, current, shapers };
    drawSensitivity([current, ...shapers], s);
    stale.drawn("sensitivity", s);
  },
  (e, { s }) => {
    showError("sensitivity", e, "method");
    stale.failed("sensitivity", s, e);
  },
);

let last = null; // what the chart shows: {s, current, shapers}

/**
 * Draws `sens`, the sensitivity of the state `s`'s design (POST /api/sensitivity), beside the
 * shapers': at once when theirs are known for this move, else once they arrive.
 */
function showSensitivity(sens, s) {
  clearErrors("sensitivity");
  const current = adapt.sensitivity(sens);
  if (last && keyOf(comparatorReq(last.s, "zv")) === keyOf(comparatorReq(s, "zv"))) {
    last = { ...last, s, current };
    drawSensitivity([current, ...last.shapers], s);
    stale.drawn("sensitivity", s);
    return;
  }
  shaperChannel.push({ s, current });
}

/**
 * The current design's sensitivity, asked once its step is drawn (design.js), newest wins: the
 * curves are a third of what a step's answer would carry, and the step draws without them.
 */
const currentChannel = channel(
  ({ s }, signal) => sensitivityCached(liveReq(s, s.method), signal, SENS_OPTIONS),
  (sens, { s }) => showSensitivity(sens, s),
  (e, { s }) => {
    showError("sensitivity", e, "method");
    stale.failed("sensitivity", s, e);
  },
);

/** Asks for the sensitivity of state `s`'s design (after its step is drawn). */
export function follow(s) {
  currentChannel.push({ s });
}

/** The design of `s` failed: the sensitivity shown is not of it. */
export function sensitivityFailed(e, s) {
  stale.failed("sensitivity", s, e);
}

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
  const labels = [`${METHOD_LABELS[s.method]} (current)`, ...SHAPER_METHODS.map((m) => METHOD_LABELS[m])];
  const colors = [COLORS.current, ...SHAPER_METHODS.map((m) => COLORS[m])];
  const missing = results.map((r, i) => (r ? null : [labels[i], i ? comparatorUnavailable(s, SHAPER_METHODS[i - 1]) : null])).filter(Boolean);
  // each shaper left out with the page's reason, or the server's refusal
  $("sens-note").textContent = missing.length ? `not shown: ${missing.map(([l, why]) => why ?? `${l} (refused by the server)`).join("; ")}` : "shaded: under the tolerance";
  const curves = results
    .map((r, i) => {
      if (!r) return null;
      const c = pick(r);
      if (!c || !c.ratio) return null;
      return { label: labels[i], color: colors[i], current: i === 0, ratio: c.ratio, value: c.value, width: c.width };
    })
    .filter(Boolean);
  // modes from a record: the axis in Hz of the chosen mode first, the ratio on top
  if (curves.length) plots.sens.draw({ curves, tolerance: cur.tolerance, modeHz: hzFirst(s) ? mode / (2 * Math.PI) : null });
}

export function bind() {
  onChange((c) => {
    if (c.has("sens_mode", "sens_zeta") && last) drawSensitivity([last.current, ...last.shapers], state);
  });
}
