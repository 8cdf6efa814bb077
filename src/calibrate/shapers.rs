//! The classic impulse shapers a 3D printer's firmware runs (ZV, MZV, ZVD, EI, 2-hump and
//! 3-hump EI) as docs/calibrate.md defines them, and the three figures of any impulse
//! train: its vibration ratio, its smoothing and the largest acceleration within a
//! smoothing. Times in s, amplitudes unnormalised (every figure divides by ΣA).

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

use crate::identify::shaper_vibration_ratio;

/// Acceleration (mm/s²) at which `smoothing` is reported.
pub const SMOOTHING_ACCEL: f64 = 5000.0;
/// The smoothing `max_accel` keeps to (mm).
pub const MAX_ACCEL_SMOOTHING: f64 = 0.12;
/// The largest acceleration `max_accel` searches (mm/s²): 1000 g.
pub const MAX_ACCEL_CEILING: f64 = 1e7;
/// The EI family's tolerated vibration V (5 %).
const EI_TOLERANCE: f64 = 0.05;

crate::named::named_enum! {
    /// A classic shaper, by the name printer firmware gives it (`name()`: the name firmware
    /// takes, `shaper_type_x = mzv`).
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
    #[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
    pub enum ClassicShaper {
        Zv = "zv",
        Mzv = "mzv",
        Zvd = "zvd",
        Ei = "ei",
        TwoHumpEi = "2hump_ei",
        ThreeHumpEi = "3hump_ei",
    }
}

/// The shapers fitted when `shapers` is absent, in the order they are compared (ZVD only
/// on request, as Klipper does).
pub const DEFAULT_SHAPERS: [ClassicShaper; 5] = [
    ClassicShaper::Zv,
    ClassicShaper::Mzv,
    ClassicShaper::Ei,
    ClassicShaper::TwoHumpEi,
    ClassicShaper::ThreeHumpEi,
];

/// The highest shaper frequency scanned (Hz), and the scan's step.
pub const SCAN_MAX_HZ: f64 = 150.0;
pub const SCAN_STEP_HZ: f64 = 0.2;

/// An impulse train: amplitudes `amplitudes[i]` at `times[i]` (s), times increasing from 0.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Impulses {
    pub amplitudes: Vec<f64>,
    pub times: Vec<f64>,
}

/// 2-hump EI: rows of (c₀, c₁, c₂, c₃) of T_i/τ_s and of A_i, polynomials in ζ_s.
const TWO_HUMP_T: [[f64; 4]; 4] = [
    [0.0, 0.0, 0.0, 0.0],
    [0.49890, 0.16270, -0.54262, 6.16180],
    [0.99748, 0.18382, -1.58270, 8.17120],
    [1.49920, -0.09297, -0.28338, 1.85710],
];
const TWO_HUMP_A: [[f64; 4]; 4] = [
    [0.16054, 0.76699, 2.26560, -1.22750],
    [0.33911, 0.45081, -2.58080, 1.73650],
    [0.34089, -0.61533, -0.68765, 0.42261],
    [0.15997, -0.60246, 1.00280, -0.93145],
];
const THREE_HUMP_T: [[f64; 4]; 5] = [
    [0.0, 0.0, 0.0, 0.0],
    [0.49974, 0.23834, 0.44559, 12.4720],
    [0.99849, 0.29808, -2.36460, 23.3990],
    [1.49870, 0.10306, -2.01390, 17.0320],
    [1.99960, -0.28231, 0.61536, 5.40450],
];
const THREE_HUMP_A: [[f64; 4]; 5] = [
    [0.11275, 0.76632, 3.29160, -1.44380],
    [0.23698, 0.61164, -2.57850, 4.85220],
    [0.30008, -0.19062, -2.14560, 0.13744],
    [0.23775, -0.73297, 0.46885, -2.08650],
    [0.11244, -0.45439, 0.96382, -1.46000],
];

fn cubic(c: &[f64; 4], z: f64) -> f64 {
    c[0] + z * (c[1] + z * (c[2] + z * c[3]))
}

/// MZV's undamped amplitudes: the least-squares solution of ΣA_j = 1 and, for i = 0, 1,
/// Σ_j A_j cos(2π(1 + i/τ)·0.375 j) = Σ_j A_j sin(…) = 0, τ = 1.5 (docs/calibrate.md).
pub fn mzv_undamped() -> [f64; 3] {
    let tau = 1.5;
    let mut rows: Vec<([f64; 3], f64)> = vec![([1.0; 3], 1.0)];
    for i in 0..2 {
        let w = 2.0 * PI * (1.0 + i as f64 / tau) * 0.375;
        rows.push((std::array::from_fn(|j| (w * j as f64).cos()), 0.0));
        rows.push((std::array::from_fn(|j| (w * j as f64).sin()), 0.0));
    }
    let mut ata = nalgebra::Matrix3::<f64>::zeros();
    let mut atb = nalgebra::Vector3::<f64>::zeros();
    for (r, y) in &rows {
        let r = nalgebra::Vector3::from_row_slice(r);
        ata += r * r.transpose();
        atb += r * *y;
    }
    // The first row alone makes AᵀA positive definite: the solve cannot fail.
    let x = ata
        .cholesky()
        .expect("AᵀA of the MZV system is positive definite")
        .solve(&atb);
    [x[0], x[1], x[2]]
}

impl ClassicShaper {
    /// The lowest frequency scanned for this shaper (Hz).
    pub fn min_frequency_hz(self) -> f64 {
        match self {
            ClassicShaper::Zv => 21.0,
            ClassicShaper::Mzv => 23.0,
            ClassicShaper::Zvd | ClassicShaper::Ei => 29.0,
            ClassicShaper::TwoHumpEi => 39.0,
            ClassicShaper::ThreeHumpEi => 48.0,
        }
    }

    /// The shaper at frequency `f` (Hz) for damping ratio ζ_s (docs/calibrate.md, "The
    /// shapers"): d = √(1 − ζ_s²), t_d = 1/(f d), K = e^{−ζ_s π/d}.
    pub fn impulses(self, f: f64, zeta: f64) -> Impulses {
        let d = (1.0 - zeta * zeta).sqrt();
        let td = 1.0 / (f * d);
        let k = (-zeta * PI / d).exp();
        let (amplitudes, times) = match self {
            ClassicShaper::Zv => (vec![1.0, k], vec![0.0, 0.5 * td]),
            ClassicShaper::Zvd => (vec![1.0, 2.0 * k, k * k], vec![0.0, 0.5 * td, td]),
            ClassicShaper::Mzv => {
                let km = (-0.75 * zeta * PI / d).exp();
                let a = mzv_undamped();
                (
                    (0..3).map(|j| a[j] * km.powi(j as i32)).collect(),
                    (0..3).map(|j| j as f64 * 0.375 * td).collect(),
                )
            }
            ClassicShaper::Ei => {
                let v = EI_TOLERANCE;
                let z = zeta;
                let a1 = 0.24968
                    + 0.24961 * v
                    + (0.80008 + 1.23328 * v) * z
                    + (0.49599 + 3.17316 * v) * z * z;
                let a3 = 0.25149
                    + 0.21474 * v
                    + (-0.83249 + 1.41498 * v) * z
                    + (0.85181 - 4.90094 * v) * z * z;
                let t2 = 0.4999
                    + (0.46159 + 8.57843 * v) * v * z
                    + (4.26169 - 108.644 * v) * v * z * z
                    + (1.75601 + 336.989 * v) * v * z * z * z;
                (vec![a1, 1.0 - a1 - a3, a3], vec![0.0, t2 * td, td])
            }
            ClassicShaper::TwoHumpEi => (
                TWO_HUMP_A.iter().map(|c| cubic(c, zeta)).collect(),
                TWO_HUMP_T.iter().map(|c| cubic(c, zeta) / f).collect(),
            ),
            ClassicShaper::ThreeHumpEi => (
                THREE_HUMP_A.iter().map(|c| cubic(c, zeta)).collect(),
                THREE_HUMP_T.iter().map(|c| cubic(c, zeta) / f).collect(),
            ),
        };
        Impulses { amplitudes, times }
    }
}

impl Impulses {
    /// (time, amplitude) pairs, the form [`shaper_vibration_ratio`] takes.
    pub fn pairs(&self) -> Vec<(f64, f64)> {
        self.times
            .iter()
            .copied()
            .zip(self.amplitudes.iter().copied())
            .collect()
    }

    /// The vibration ratio at `f` (Hz) for a mode of damping ζ: the residual after the
    /// shaped step over the unshaped step's, |Σ A_i e^{−ζω(T_n − T_i)} e^{iω_d T_i}| / ΣA
    /// (docs/calibrate.md).
    pub fn vibration_ratio(&self, f: f64, zeta: f64) -> f64 {
        shaper_vibration_ratio(&self.pairs(), 2.0 * PI * f, zeta)
    }

    /// The last impulse's time (s).
    pub fn duration(&self) -> f64 {
        self.times.last().copied().unwrap_or(0.0)
    }

    /// Smoothing (mm) at acceleration `accel` (mm/s²) and square-corner velocity `scv`
    /// (mm/s): with t̄ = ΣA_iT_i/ΣA, s90 = √2/ΣA · Σ_{T_i ≥ t̄} A_i (scv + (a/2)(T_i − t̄))(T_i − t̄),
    /// s180 = 1/ΣA · Σ A_i (a/2)(T_i − t̄)², the larger of the two (docs/calibrate.md).
    pub fn smoothing(&self, accel: f64, scv: f64) -> f64 {
        let sum: f64 = self.amplitudes.iter().sum();
        let mean = self
            .amplitudes
            .iter()
            .zip(&self.times)
            .map(|(a, t)| a * t)
            .sum::<f64>()
            / sum;
        let (mut s90, mut s180) = (0.0, 0.0);
        for (a, t) in self.amplitudes.iter().zip(&self.times) {
            let dt = t - mean;
            if dt >= 0.0 {
                s90 += a * (scv + 0.5 * accel * dt) * dt;
            }
            s180 += a * 0.5 * accel * dt * dt;
        }
        (s90 * std::f64::consts::SQRT_2 / sum).max(s180 / sum)
    }

    /// The largest acceleration (mm/s²) whose smoothing is at most `target` (mm): bisection
    /// on the increasing smoothing(a), to 1e-6 relative. `None` when even a → 0 exceeds the
    /// target (s90 at zero acceleration is √2·scv·Σ_{T_i ≥ t̄} A_i (T_i − t̄)/ΣA), or when
    /// accelerations past [`MAX_ACCEL_CEILING`] still keep to it (a train of coincident
    /// impulses has no smoothing).
    pub fn max_accel(&self, scv: f64, target: f64) -> Option<f64> {
        if self.smoothing(0.0, scv) > target {
            return None;
        }
        let mut hi = 1000.0;
        while self.smoothing(hi, scv) <= target {
            hi *= 2.0;
            if hi > MAX_ACCEL_CEILING {
                return None;
            }
        }
        let mut lo = 0.0;
        while hi - lo > 1e-6 * hi {
            let mid = 0.5 * (lo + hi);
            if self.smoothing(mid, scv) <= target {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Some(lo)
    }
}
