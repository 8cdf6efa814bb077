// (6) The sensitivity of the current design beside the ZV, ZVD and EI shapers: residual
// vibration against ω/ω_design, the tolerance band shaded, each curve's band width in its
// legend.

import {
  axis,
  line,
  fmtTick,
  scaledAxis,
  baseOpts,
  hband,
  resample,
} from "./common.js";

/** The sensitivity chart: gives `sens` its `draw`. */
export function sensitivityChart(sens) {
  sens.draw = ({ curves, tolerance, modeHz = null }) => {
    sens.extra.tolerance = tolerance;
    sens.extra.modeHz = modeHz;
    const x = curves[0].ratio;
    const series = [
      modeHz
        ? { label: "f", value: (u, v) => (v == null ? "–" : `${fmtTick(v * sens.extra.modeHz)} Hz (${fmtTick(v)} × ω_design)`) }
        : { label: "ω / ω_design" },
    ];
    const data = [x];
    for (const c of curves) {
      series.push(
        line(
          `${c.label}${c.width != null ? ` (band ${c.width.toFixed(3)})` : ""}`,
          c.color,
          { width: c.current ? 2 : 1.25 },
        ),
      );
      data.push(resample(c.ratio, c.value, x));
    }
    sens.render(
      `n|${modeHz ? "hz" : "ratio"}|${curves.map((c) => c.label).join(",")}`,
      () =>
        baseOpts("ω / ω_design (–)", "residual vibration (rad per rad)", {
          series,
          // modes from a measured record: the frequency in Hz of the chosen mode below, the ratio on top
          ...(modeHz
            ? {
                axes: [
                  scaledAxis("f (Hz)", "x", 2, () => sens.extra.modeHz),
                  axis("residual vibration (rad per rad)"),
                  axis("ω / ω_design (–)", { scale: "x", side: 0, grid: { show: false } }),
                ],
              }
            : {}),
          hooks: {
            drawClear: [
              (u) => {
                if (sens.extra.tolerance > 0) hband(u, "y", 0, sens.extra.tolerance, "rgba(46, 125, 50, 0.14)");
              },
            ],
          },
        }),
      data,
      { xUnit: modeHz ? "Hz" : "ratio" },
    );
    // setData keeps the series' labels: each curve's band width (it changes with ρ and T)
    // is written into its legend row here.
    const rows = sens.u?.root.querySelectorAll(".u-legend .u-series");
    series.forEach((s, i) => {
      if (!i || !sens.u) return;
      sens.u.series[i].label = s.label;
      const el = rows?.[i]?.querySelector(".u-label");
      if (el && el.textContent !== s.label) el.textContent = s.label;
    });
  };
  return sens;
}
