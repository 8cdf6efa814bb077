// (2) The spectrum |A(ω)| in dB over the bang-bang's, with the ±w windows shaded (per segment
// when each segment has its own modes), in rad/s or, for modes from a measured record, in Hz.

import {
  TAU,
  COLORS,
  axis,
  line,
  dashed,
  dotted,
  fmtTick,
  hzAxis,
  scaledAxis,
  baseOpts,
  vline,
  vband,
  topLabel,
  resample,
} from "./common.js";

/** Window fill and mode line per versine segment (modes per segment from the robot). */
const SEGMENT_BANDS = [
  ["rgba(255, 179, 0, 0.22)", "rgba(230, 126, 0, 0.6)"],
  ["rgba(30, 136, 229, 0.18)", "rgba(21, 101, 192, 0.65)"],
  ["rgba(67, 160, 71, 0.18)", "rgba(46, 125, 50, 0.65)"],
  ["rgba(142, 36, 170, 0.16)", "rgba(106, 27, 154, 0.65)"],
];

/** The spectrum chart: gives `spectrum` its `draw`. */
export function spectrumChart(spectrum) {
  spectrum.draw = ({ current, windows, seq, rho, hzFirst = false, extra = [] }) => {
    spectrum.extra.windows = windows;
    const x = current.omega;
    const series = [
      hzFirst ? { label: "f", value: (u, v) => (v == null ? "–" : `${fmtTick(v / TAU)} Hz (${fmtTick(v)} rad/s)`) } : { label: "ω (rad/s)" },
      line("current", COLORS.current, { width: 2 }),
      line("bang-bang", COLORS.bang_bang, { dash: dashed, width: 1 }),
    ];
    const data = [x, current.db, current.bangBangDb ?? x.map(() => null)];
    // other commands (the optimised one), each {label, color, dash, spectrum: {omega, db}}
    for (const e of extra) {
      series.push(line(e.label, e.color, { width: 1.5, dash: e.dash ?? [] }));
      data.push(resample(e.spectrum.omega, e.spectrum.db, x));
    }
    // |A(0)| = 0 for a rest-to-rest move: keep −∞ dB near ω = 0 from flattening the troughs.
    let lo = Infinity;
    let hi = -Infinity;
    for (let i = 0; i < x.length; i++) {
      if (x[i] < 0.5) continue;
      for (const col of data.slice(1)) {
        const v = col[i];
        if (v === null || !Number.isFinite(v)) continue;
        lo = Math.min(lo, v);
        hi = Math.max(hi, v);
      }
    }
    spectrum.extra.yrange = Number.isFinite(lo) ? [Math.max(lo, hi - 120) - 5, hi + 5] : null;
    // modes from a measured record: Hz below (the record's unit), rad/s on top
    const axes = hzFirst
      ? [scaledAxis("f (Hz)", "x", 2, () => 1 / TAU), axis("|A(ω)| (dB)"), scaledAxis("ω (rad/s)", "x", 0, () => 1, { grid: { show: false } })]
      : [axis("ω (rad/s)"), axis("|A(ω)| (dB)"), hzAxis("x", 0)];
    spectrum.render(
      `s|${hzFirst ? "hz" : "rad"}|${extra.map((e) => e.label).join(",")}`,
      () =>
        baseOpts("ω (rad/s)", "|A(ω)| (dB re 1 rad/s² · s per rad)", {
          series,
          scales: {
            x: { time: false },
            y: { range: (u, min, max) => spectrum.extra.yrange ?? [min, max] },
          },
          axes,
          hooks: {
            drawClear: [
              (u) => {
                // Windows carry their segment when each segment has its own modes.
                const perSegment = (spectrum.extra.windows ?? []).some((w) => w.segment > 0);
                for (const w of spectrum.extra.windows ?? []) {
                  const [fill, line] = SEGMENT_BANDS[(w.segment ?? 0) % SEGMENT_BANDS.length];
                  vband(u, w.low, w.high, fill);
                  vline(u, w.mode, line, 1, dotted);
                  if (perSegment) topLabel(u, w.mode, `S${w.segment + 1}`, line, w.segment);
                }
              },
            ],
          },
        }),
      data,
      { seq, rho, xUnit: hzFirst ? "Hz" : "rad/s" },
    );
  };
  return spectrum;
}
