// The sensitivity panel: the residual vibration against ω/ω_design of the current design
// (from the design's own answer, design.js) beside the ZV, ZVD and EI shapers (asked once per
// move and modes: they do not change with ρ), for the chosen mode and damping.

import * as adapt from "./adapt.js";
import { clearErrors, showError } from "./errors.js";
import { fmt } from "./format.js";
import { comparatorReq, hzFirst, keyOf, onChange, plots, state } from "./page.js";
import { COLORS, METHOD_LABELS } from "./plots/index.js";
import { channel, sensitivityCached } from "./requests.js";
import { sensitivityOptions } from "./design.js";
import * as stale from "./stale.js";
import { comparatorUnavailable } from "./state.js";

const $ = (id) => document.getElementById(id);
const SHAPERS = ["zv", "zvd", "ei"];

const shaperChannel = channel(
  async ({ s }) =>
    Promise.all(SHAPERS.map((m) => (comparatorUnavailable(s, m) ? null : sensitivityCached(comparatorReq(s, m), undefined, sensitivityOptions(s).options).then(adapt.sensitivity)))),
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
 * Draws `sens`, the sensitivity of the state `s`'s design (its `output.sensitivity`), beside
 * the shapers': at once when theirs are known for this move, else once they arrive.
 */
export function showSensitivity(sens, s) {
  const current = adapt.sensitivity(sens);
  if (last && keyOf(comparatorReq(last.s, "zv")) === keyOf(comparatorReq(s, "zv"))) {
    last = { ...last, s, current };
    drawSensitivity([current, ...last.shapers], s);
    stale.drawn("sensitivity", s);
    return;
  }
  shaperChannel.push({ s, current });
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
  const labels = [`${METHOD_LABELS[s.method]} (current)`, "ZV", "ZVD", "EI"];
  const colors = [COLORS.current, COLORS.zv, COLORS.zvd, COLORS.ei];
  const missing = results.map((r, i) => (r ? null : labels[i])).filter(Boolean);
  const { dropped } = sensitivityOptions(s);
  const notes = [missing.length ? `${missing.join(", ")}: longer than the move, not shown` : "shaded: under the tolerance"];
  if (dropped.length) notes.push(`ζ = ${dropped.join(", ")} left out: at T = ${s.move_time} s its decay ζ·ω·T passes 600 (a longer move needs less damping to be drawn)`);
  $("sens-note").textContent = notes.join("; ");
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
