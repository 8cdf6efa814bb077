// The comparison table: the current design against the other design methods at the same ρ
// (closed-form L2, constrained L2, L1), the bang-bang, the polynomial and every input shaper
// the server has (GET /api/defaults `methods`) on the same move, with their simulated
// metrics once simulated. A shaper longer than the move, or with more impulses than the
// server takes, is shown as n/a with the reason, without asking the server.

import { showError } from "./errors.js";
import { fmt, settling } from "./format.js";
import { optimisationStale, shownOptimisation } from "./optimize.js";
import { comparatorReq, designValid, fullReq, keyOf, liveReq, onChange, simOf, simulatedTime, state } from "./page.js";
import { COLORS, METHOD_LABELS } from "./plots/index.js";
import { designCached } from "./requests.js";
import { p95For } from "./robustness.js";
import { COMPARATOR_METHODS, FIT_METHODS, comparatorUnavailable } from "./state.js";

/** The table's methods after the current one: the fits (each at the same ρ), the comparators. */
export const comparedMethods = (current) => [...FIT_METHODS, ...COMPARATOR_METHODS].filter((m) => m !== current);
/** The other designs follow a ρ drag once it pauses this long (they are not in its step). */
const DESIGNS_AFTER_MS = 150;

const $ = (id) => document.getElementById(id);
const compareRows = new Map(); // method → {tr, result, shown: the key of the text shown}

function rowFor(method) {
  if (compareRows.has(method)) return compareRows.get(method);
  const tr = document.createElement("tr");
  tr.dataset.method = method;
  $("compare").tBodies[0].append(tr);
  const row = { tr, result: null, shown: null };
  compareRows.set(method, row);
  return row;
}

/**
 * Writes the table; a row whose text is what it shows is not touched, so a ρ step that leaves
 * the comparators as they are costs no layout (and the table's width, for the scroll cue, is
 * read by the ResizeObserver after the browser's own layout, never forced here).
 */
export function renderCompare() {
  // the optimised command (Optimise on the robot) beside the current design, until the next one
  const opt = shownOptimisation();
  const order = [state.method, ...(opt ? ["optimised"] : []), ...comparedMethods(state.method)];
  const tbody = $("compare").tBodies[0];
  for (const [m, row] of compareRows) if (!order.includes(m)) (row.tr.remove(), compareRows.delete(m));
  order.forEach((m, i) => {
    const row = rowFor(m);
    if (tbody.rows[i] !== row.tr) tbody.insertBefore(row.tr, tbody.rows[i] ?? null);
    const optimised = m === "optimised";
    const r = optimised ? opt.raw.design : row.result && !row.result.unavailable ? row.result : null;
    const why = optimised ? null : row.result?.unavailable;
    // the optimisation's own full-model simulation (its metrics), over the server's default duration
    const sim = optimised ? { metrics: opt.raw.metrics, tEnd: simulatedTime(opt.raw.design.move_time) } : simOf(keyOf(fullReq(state, m)));
    const old = optimised ? optimisationStale() : null;
    const current = m === state.method;
    const cells = [
      r ? fmt(Math.max(...r.peak_acceleration), 4) : "…",
      r ? fmt(r.scaled_magnitude_db, 4) : "…",
      r ? fmt(r.residual_magnitude_db, 4) : "…",
      sim ? fmt(sim.metrics.a_rv, 3) : "–",
      sim ? fmt(sim.metrics.delta_xy * 1000, 3) : "–",
      sim ? settling(sim.metrics, sim.tEnd) : "–",
    ];
    // the last robustness study's p95 a_rv: blank with the reason until run, greyed once stale
    const p95 = p95For(m);
    const shown = keyOf({ current, why, cells, p95, old, id: optimised ? opt.id : null });
    if (row.shown === shown) return;
    row.shown = shown;
    row.tr.className = current ? "current" : old ? "stale" : "";
    row.tr.title = old ?? "";
    // built with the DOM, not markup: the server's CSP allows no inline style attribute
    const swatch = document.createElement("span");
    swatch.className = "swatch";
    swatch.style.background = current ? COLORS.current : old ? COLORS.stale : COLORS[m];
    const name = document.createElement("td");
    name.append(swatch, `${METHOD_LABELS[m]}${current ? " (current)" : ""}`);
    const td = (text, cls) => {
      const c = document.createElement("td");
      c.textContent = text;
      if (cls) c.className = cls;
      return c;
    };
    if (why) {
      const na = td("n/a: longer than the move", "na");
      na.colSpan = 7;
      na.title = why;
      row.tr.replaceChildren(name, na);
      return;
    }
    const robust = td(p95.value === undefined ? "" : fmt(p95.value, 3), p95.stale ? "p95 stale" : "p95");
    robust.title = p95.why ?? p95.stale ?? "95th percentile of a_rv over the study's drawn robots";
    if (p95.value !== undefined) robust.dataset.value = String(p95.value);
    row.tr.replaceChildren(name, ...cells.map((c) => td(c)), robust);
  });
}

/** Says the table scrolls when it is wider than its card. */
function scrollCue() {
  const wrap = $("compare-wrap");
  const more = wrap.scrollWidth > wrap.clientWidth + 1;
  $("compare-scroll").hidden = !more;
  wrap.classList.toggle("overflowing", more);
}

export function bind() {
  // the card's width and the table's (its text) both change whether it scrolls
  const ro = new ResizeObserver(scrollCue);
  ro.observe($("compare-wrap"));
  ro.observe($("compare"));
  let timer = null;
  onChange((c) => {
    if (!c.designChanged || c.bad) return;
    clearTimeout(timer);
    timer = setTimeout(() => designValid(state) && refreshDesigns(state), DESIGNS_AFTER_MS);
  }, { deferLive: true });
}

/** The other design methods at the state's ρ (numbers only), then the table. */
export async function refreshDesigns(s) {
  await Promise.all(
    FIT_METHODS.filter((m) => m !== s.method).map(async (m) => {
      try {
        rowFor(m).result = await designCached(liveReq(s, m), { profile_points: 2, trajectory: false });
      } catch (e) {
        rowFor(m).result = null;
      }
    }),
  );
  if (s === state) renderCompare();
}

export function updateCompareCurrent(d, s) {
  rowFor(s.method).result = d;
  renderCompare();
}

export async function refreshComparators(s) {
  await Promise.all(
    COMPARATOR_METHODS.filter((m) => m !== s.method).map(async (m) => {
      const why = comparatorUnavailable(s, m);
      if (why) {
        rowFor(m).result = { unavailable: why };
        return;
      }
      try {
        // the table shows numbers only: no trajectory, the profile's two ends
        rowFor(m).result = await designCached(comparatorReq(s, m), { profile_points: 2, trajectory: false });
      } catch (e) {
        rowFor(m).result = null;
        if (m === "bang_bang") showError("comparators", e, "method");
      }
    }),
  );
  if (s === state) renderCompare();
}
