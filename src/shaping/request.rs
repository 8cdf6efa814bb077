//! The design request: one serde type shared by the CLI and the REST API (SPEC §2).
//! Every field but `basis` and `method` defaults to the thesis' benchmark.

use serde::{Deserialize, Serialize};

use super::ShapingError;

/// The basis whose harmonics build a shaped command (SPEC §1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Basis {
    /// Ramped sinusoid, SPEC §1.1.
    RampedSinusoid,
    /// Segmented versine, SPEC §1.2.
    Versine,
}

/// How a command is designed: the three fits of SPEC §2 and the comparators of SPEC §5.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// Thesis eq. 3.5–3.8: unconstrained L2 fit, normalised by its continuous peak.
    ClosedForm,
    /// L2 fit with the box −1 ≤ f* ≤ 1 on the grid (a QP).
    ConstrainedL2,
    /// Thesis eq. 3.27–3.29: L1 fit with the box (a QP).
    L1,
    /// The unshaped bang-bang.
    BangBang,
    /// A quintic (minimum-jerk) rest-to-rest polynomial.
    Polynomial,
    /// Zero-vibration input shaper on a shortened bang-bang.
    Zv,
    /// Zero-vibration-derivative input shaper.
    Zvd,
    /// Extra-insensitive input shaper.
    Ei,
}

impl Method {
    /// True for the three fitted designs, false for the comparators.
    pub fn is_fit(self) -> bool {
        matches!(
            self,
            Method::ClosedForm | Method::ConstrainedL2 | Method::L1
        )
    }
}

/// Mode frequencies (rad/s): one list for every segment, or (versine) one list per segment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Modes {
    Shared(Vec<f64>),
    PerSegment(Vec<Vec<f64>>),
}

/// A design request. Units: rad/s for `modes`, s for `move_time`, link rad for `displacement`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DesignRequest {
    pub basis: Basis,
    pub method: Method,
    /// Number of harmonics L, 1..=60.
    #[serde(default = "defaults::harmonics")]
    pub harmonics: usize,
    /// Weighting factor ρ of the frequency penalty, 0..=1e9.
    #[serde(default = "defaults::rho")]
    pub rho: f64,
    /// Duration of the whole move T (s), (0, 600]. A versine segment lasts T / segments.
    #[serde(default = "defaults::move_time")]
    pub move_time: f64,
    /// Mode frequencies to suppress (rad/s), 1..=8 per list, each > 0.
    #[serde(default = "defaults::modes")]
    pub modes: Modes,
    /// Half-width of each penalised window, as a fraction of the mode, (0, 0.5].
    #[serde(default = "defaults::window")]
    pub window: f64,
    /// Penalised frequencies per window, 1..=101.
    #[serde(default = "defaults::window_points")]
    pub window_points: usize,
    /// Grid points N (per segment), 8L..=20000.
    #[serde(default = "defaults::grid_points")]
    pub grid_points: usize,
    /// Versine segments n_seg, even, 2..=16.
    #[serde(default = "defaults::segments")]
    pub segments: usize,
    /// Link displacement of each joint (rad); motor displacement = gear_ratio × this.
    #[serde(default = "defaults::displacement")]
    pub displacement: Vec<f64>,
    /// Belt ratio r between motor and link, (0, 1000].
    #[serde(default = "defaults::gear_ratio")]
    pub gear_ratio: f64,
    /// Optional hard cap on G (peak acceleration / bang-bang acceleration), ≥ 1.
    #[serde(default)]
    pub max_scale: Option<f64>,
    /// Optional hard cap ε on |F*(W_i)| at every penalised frequency, > 0.
    #[serde(default)]
    pub max_window_magnitude: Option<f64>,
    /// Rate (Hz) at which the profile and trajectories are sampled, 10..=100000.
    #[serde(default = "defaults::sample_rate")]
    pub sample_rate: f64,
    /// Design damping ratio ζ of the input shapers, [0, 0.9].
    #[serde(default)]
    pub damping: f64,
    /// Vibration tolerance V of the EI shaper, (0, 0.25].
    #[serde(default = "defaults::ei_tolerance")]
    pub ei_tolerance: f64,
    /// Solve the constrained QPs by cutting planes (default). `false` puts every box row of
    /// the grid into one QP: slower, the same optimum; kept to verify and benchmark the former.
    #[serde(default = "defaults::cutting_planes")]
    pub cutting_planes: bool,
}

/// The benchmark defaults (thesis ch. 3–4; SPEC §3.1, §4.3).
pub mod defaults {
    use super::Modes;
    pub fn harmonics() -> usize {
        20
    }
    pub fn rho() -> f64 {
        0.01
    }
    pub fn move_time() -> f64 {
        2.0
    }
    pub fn modes() -> Modes {
        Modes::Shared(vec![3.79, 15.3])
    }
    pub fn window() -> f64 {
        0.10
    }
    pub fn window_points() -> usize {
        11
    }
    pub fn grid_points() -> usize {
        2000
    }
    pub fn segments() -> usize {
        2
    }
    pub fn displacement() -> Vec<f64> {
        vec![1.2, 1.2]
    }
    pub fn gear_ratio() -> f64 {
        5.0
    }
    pub fn sample_rate() -> f64 {
        2000.0
    }
    pub fn ei_tolerance() -> f64 {
        0.05
    }
    pub fn cutting_planes() -> bool {
        true
    }
}

impl DesignRequest {
    /// The benchmark problem for a basis and a method.
    pub fn benchmark(basis: Basis, method: Method) -> Self {
        DesignRequest {
            basis,
            method,
            harmonics: defaults::harmonics(),
            rho: defaults::rho(),
            move_time: defaults::move_time(),
            modes: defaults::modes(),
            window: defaults::window(),
            window_points: defaults::window_points(),
            grid_points: defaults::grid_points(),
            segments: defaults::segments(),
            displacement: defaults::displacement(),
            gear_ratio: defaults::gear_ratio(),
            max_scale: None,
            max_window_magnitude: None,
            sample_rate: defaults::sample_rate(),
            damping: 0.0,
            ei_tolerance: defaults::ei_tolerance(),
            cutting_planes: true,
        }
    }
}

/// Limits of the request fields, so the docs, the CLI help and the checks agree.
pub mod limits {
    pub const HARMONICS: (usize, usize) = (1, 60);
    pub const RHO_MAX: f64 = 1e9;
    pub const MOVE_TIME_MAX: f64 = 600.0;
    pub const MODES: (usize, usize) = (1, 8);
    pub const WINDOW_MAX: f64 = 0.5;
    pub const WINDOW_POINTS: (usize, usize) = (1, 101);
    pub const GRID_POINTS_PER_HARMONIC: usize = 8;
    pub const GRID_POINTS_MAX: usize = 20000;
    pub const SEGMENTS: (usize, usize) = (2, 16);
    pub const JOINTS: (usize, usize) = (1, 8);
    pub const DISPLACEMENT_MAX: f64 = 100.0;
    pub const GEAR_RATIO_MAX: f64 = 1000.0;
    pub const SAMPLE_RATE: (f64, f64) = (10.0, 100_000.0);
    /// 600 s at 2 kHz: the longest move at the controller rate.
    pub const SAMPLES_MAX: f64 = 1_200_000.0;
    pub const DAMPING_MAX: f64 = 0.9;
    pub const EI_TOLERANCE_MAX: f64 = 0.25;
}

fn check_finite(field: &str, v: f64) -> Result<(), ShapingError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(ShapingError::invalid(field, v, "a finite number"))
    }
}

fn check_range(field: &str, v: f64, lo: f64, hi: f64, open_lo: bool) -> Result<(), ShapingError> {
    check_finite(field, v)?;
    let ok_lo = if open_lo { v > lo } else { v >= lo };
    if ok_lo && v <= hi {
        Ok(())
    } else {
        let l = if open_lo { "(" } else { "[" };
        Err(ShapingError::invalid(
            field,
            v,
            format!("a number in {l}{lo}, {hi}]"),
        ))
    }
}

fn check_count(field: &str, v: usize, lo: usize, hi: usize) -> Result<(), ShapingError> {
    if (lo..=hi).contains(&v) {
        Ok(())
    } else {
        Err(ShapingError::invalid(
            field,
            v,
            format!("an integer in {lo}..={hi}"),
        ))
    }
}

fn check_modes(field: &str, modes: &[f64]) -> Result<(), ShapingError> {
    let (lo, hi) = limits::MODES;
    if !(lo..=hi).contains(&modes.len()) {
        return Err(ShapingError::invalid(
            field,
            format!("{} modes", modes.len()),
            format!("{lo}..={hi} mode frequencies"),
        ));
    }
    for (i, &w) in modes.iter().enumerate() {
        check_range(&format!("{field}[{i}]"), w, 0.0, 1e6, true)?;
    }
    Ok(())
}

impl DesignRequest {
    /// Check every field against its documented range (SPEC §2; the limits above).
    pub fn validate(&self) -> Result<(), ShapingError> {
        use limits::*;
        check_count("harmonics", self.harmonics, HARMONICS.0, HARMONICS.1)?;
        check_range("rho", self.rho, 0.0, RHO_MAX, false)?;
        check_range("move_time", self.move_time, 0.0, MOVE_TIME_MAX, true)?;
        check_range("window", self.window, 0.0, WINDOW_MAX, true)?;
        check_count(
            "window_points",
            self.window_points,
            WINDOW_POINTS.0,
            WINDOW_POINTS.1,
        )?;
        check_count(
            "grid_points",
            self.grid_points,
            GRID_POINTS_PER_HARMONIC * self.harmonics,
            GRID_POINTS_MAX,
        )?;
        check_count("segments", self.segments, SEGMENTS.0, SEGMENTS.1)?;
        if self.segments % 2 != 0 {
            return Err(ShapingError::invalid(
                "segments",
                self.segments,
                "an even integer in 2..=16",
            ));
        }
        match &self.modes {
            Modes::Shared(m) => check_modes("modes", m)?,
            Modes::PerSegment(lists) => {
                if self.basis != Basis::Versine || !self.method.is_fit() {
                    return Err(ShapingError::invalid(
                        "modes",
                        "one list per segment",
                        "a single list of modes (per-segment lists are for versine designs)",
                    ));
                }
                if lists.len() != self.segments {
                    return Err(ShapingError::invalid(
                        "modes",
                        format!("{} lists", lists.len()),
                        format!("one list of modes per segment ({})", self.segments),
                    ));
                }
                for (s, m) in lists.iter().enumerate() {
                    check_modes(&format!("modes[{s}]"), m)?;
                }
            }
        }
        check_count("displacement", self.displacement.len(), JOINTS.0, JOINTS.1).map_err(|_| {
            ShapingError::invalid(
                "displacement",
                format!("{} joints", self.displacement.len()),
                format!("{}..={} link displacements", JOINTS.0, JOINTS.1),
            )
        })?;
        for (i, &d) in self.displacement.iter().enumerate() {
            check_range(
                &format!("displacement[{i}]"),
                d,
                -DISPLACEMENT_MAX,
                DISPLACEMENT_MAX,
                false,
            )?;
        }
        check_range("gear_ratio", self.gear_ratio, 0.0, GEAR_RATIO_MAX, true)?;
        if let Some(g) = self.max_scale {
            check_range("max_scale", g, 1.0, 1e6, false)?;
        }
        if let Some(e) = self.max_window_magnitude {
            check_range("max_window_magnitude", e, 0.0, 1e6, true)?;
        }
        if (self.max_scale.is_some() || self.max_window_magnitude.is_some())
            && !matches!(self.method, Method::ConstrainedL2 | Method::L1)
        {
            let field = if self.max_scale.is_some() {
                "max_scale"
            } else {
                "max_window_magnitude"
            };
            return Err(ShapingError::invalid(
                field,
                "set",
                "no cap for this method (hard caps need method constrained_l2 or l1)",
            ));
        }
        check_range(
            "sample_rate",
            self.sample_rate,
            SAMPLE_RATE.0,
            SAMPLE_RATE.1,
            false,
        )?;
        if self.sample_rate * self.move_time > SAMPLES_MAX {
            return Err(ShapingError::invalid(
                "sample_rate",
                self.sample_rate,
                format!("at most {SAMPLES_MAX} samples per move (sample_rate × move_time)"),
            ));
        }
        check_range("damping", self.damping, 0.0, DAMPING_MAX, false)?;
        check_range(
            "ei_tolerance",
            self.ei_tolerance,
            0.0,
            EI_TOLERANCE_MAX,
            true,
        )?;
        Ok(())
    }

    /// The mode list of segment `s` (the shared list for every segment if only one is given).
    pub fn segment_modes(&self, s: usize) -> &[f64] {
        match &self.modes {
            Modes::Shared(m) => m,
            Modes::PerSegment(lists) => &lists[s],
        }
    }

    /// Every mode of the request, all segments together, deduplicated in order.
    pub fn all_modes(&self) -> Vec<f64> {
        let mut out: Vec<f64> = Vec::new();
        let lists: Vec<&[f64]> = match &self.modes {
            Modes::Shared(m) => vec![m],
            Modes::PerSegment(l) => l.iter().map(|v| v.as_slice()).collect(),
        };
        for list in lists {
            for &w in list {
                if !out.contains(&w) {
                    out.push(w);
                }
            }
        }
        out
    }
}
