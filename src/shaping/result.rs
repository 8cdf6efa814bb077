//! The design result: what every design and comparator reports (docs/method.md §2, §3).

use serde::{Deserialize, Serialize};

use super::request::{Basis, Method};
use super::sensitivity::Sensitivity;
use super::spectrum::Spectrum;
use super::trajectory::MotorTrajectory;

crate::named::named_enum! {
    /// How a design's answer was reached.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
    #[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
    pub enum SolverStatus {
        /// The QP solver reached its tolerance.
        Solved = "solved",
        /// clarabel stopped at its reduced tolerance: accepted, flagged.
        AlmostSolved = "almost_solved",
        /// closed_form and the comparators, which need no solver.
        ClosedForm = "closed_form",
        /// constrained_l2 whose box is inactive: the closed-form optimum is feasible, so it
        /// is the QP's.
        UnconstrainedOptimum = "unconstrained_optimum",
        /// `"method": "given"`: explicit coefficients, nothing solved.
        Given = "given",
    }
}

crate::named::named_enum! {
    /// The algorithm that solved a design's QP.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
    #[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
    pub enum Algorithm {
        /// Goldfarb–Idnani dual active set (the default).
        ActiveSet = "active_set",
        /// clarabel's interior point (asked for, or the ρ = 0 `l1` LP).
        Clarabel = "clarabel",
        /// No QP was solved.
        None = "none",
    }
}

/// What the QP solver did. For `closed_form` and the comparators no QP is solved:
/// `status` is `closed_form`, `algorithm` `none` and `iterations` 0.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct SolverReport {
    pub status: SolverStatus,
    pub algorithm: Algorithm,
    /// Active-set iterations (a constraint added or dropped), or clarabel's interior-point
    /// iterations summed over its cutting-plane rounds.
    pub iterations: u32,
    /// Proximal-point rounds of the active-set `l1` (1 for `constrained_l2`), or clarabel's
    /// cutting-plane rounds (QP solves).
    pub rounds: u32,
    /// Active constraints at the optimum (active set), or box rows in clarabel's last QP.
    pub active_rows: usize,
    /// KKT residuals of the QP at the returned solution (worst over versine segments);
    /// null when no QP was solved.
    #[cfg_attr(feature = "openapi", schema(required = true))]
    pub kkt: Option<KktResiduals>,
    /// True when the answer came from a design cache rather than a solve: `time_ms` is then
    /// the time to look it up, not to solve.
    pub cached: bool,
    /// Wall time of the design (ms).
    pub time_ms: f64,
}

impl SolverReport {
    /// The report of a design that solved no QP (`status` closed_form,
    /// unconstrained_optimum or given), which took the time since `start`.
    pub(crate) fn without_qp(status: SolverStatus, start: std::time::Instant) -> Self {
        SolverReport {
            status,
            algorithm: Algorithm::None,
            iterations: 0,
            rounds: 0,
            active_rows: 0,
            kkt: None,
            cached: false,
            time_ms: start.elapsed().as_secs_f64() * 1e3,
        }
    }
}

/// Optimality conditions of a solved QP, each 0 at an exact optimum.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct KktResiduals {
    /// ‖G B + a − Σ uᵢ nᵢ‖∞ over max(‖a‖∞, ‖G B‖∞): the gradient of the Lagrangian,
    /// relative.
    pub stationarity: f64,
    /// Largest violation of a bound (the box in units of f*, the caps in their own units).
    pub primal_infeasibility: f64,
    /// Largest negative multiplier over the largest multiplier.
    pub dual_infeasibility: f64,
    /// Largest |uᵢ · slackᵢ|.
    pub complementarity: f64,
}

impl KktResiduals {
    /// The worse of two, entry by entry.
    pub fn max(self, o: KktResiduals) -> KktResiduals {
        KktResiduals {
            stationarity: self.stationarity.max(o.stationarity),
            primal_infeasibility: self.primal_infeasibility.max(o.primal_infeasibility),
            dual_infeasibility: self.dual_infeasibility.max(o.dual_infeasibility),
            complementarity: self.complementarity.max(o.complementarity),
        }
    }
}

/// One penalised window: mode n of segment s, [(1 − w) ω_n, (1 + w) ω_n].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Window {
    pub segment: usize,
    /// Mode frequency ω_n (rad/s).
    pub mode: f64,
    /// Window edges (rad/s).
    pub low: f64,
    pub high: f64,
    /// Mean |F*(ω_i T)| over the window (dimensionless, normalised shape).
    pub magnitude: f64,
    /// Mean |A(ω_i)| over the window of the unit-move command ((rad/s²)·s per rad).
    pub residual_magnitude: f64,
}

/// The normalised profile f*(t): sampled at the request's `sample_rate`, or at the
/// `output.profile_points` a request asked for.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Profile {
    /// Time (s).
    pub t: Vec<f64>,
    /// f*(t/T), dimensionless, |f*| ≤ 1 for the constrained designs.
    pub f: Vec<f64>,
}

/// Everything a design or comparator reports.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct DesignResult {
    pub basis: Basis,
    pub method: Method,
    /// B* (one list per versine segment; one list for RS; empty for the comparators).
    pub coefficients: Vec<Vec<f64>>,
    /// α_l of the ramped sinusoid (empty for the versine and the comparators).
    pub alphas: Vec<f64>,
    /// Γ: Γ_RS, or for the versine the largest segment Γ_V,s.
    pub gamma: f64,
    /// Γ_V,s per versine segment (empty otherwise).
    pub segment_gamma: Vec<f64>,
    /// G: peak acceleration / bang-bang acceleration (Γ² for RS, Γ_V for the versine).
    pub scale: f64,
    /// Peak motor acceleration per motor (rad/s²).
    pub peak_acceleration: Vec<f64>,
    /// Bang-bang motor acceleration per motor, 4 D_m / T² (rad/s²).
    pub bang_bang_acceleration: Vec<f64>,
    /// ∫₀¹ (u − f*)² dτ.
    pub fit_error_l2: f64,
    /// (1/N) Σ_j |u_j − f*(τ_j)|.
    pub fit_error_l1: f64,
    /// The objective the method minimised (fit + ρ E_ω), at the solver's solution before
    /// any rescaling; mean over distinct versine segments; null for the comparators.
    #[cfg_attr(feature = "openapi", schema(required = true))]
    pub objective: Option<f64>,
    /// What the fitted solution was divided by to give B*: SF = max|f_B| for closed_form
    /// (thesis eq. 3.8; at ρ = 0 it shows the Gibbs overshoot), the grid peak for a
    /// constrained fit whose box did not bind, else 1 (versine: the largest over segments).
    pub normalisation: f64,
    /// max |f*| over the move: the continuous peak, located on the grid and refined by
    /// Newton (at least the maximum on any finer grid).
    pub max_abs_profile: f64,
    /// Mean |F*| of each window, in the order of `windows`.
    pub window_magnitude: Vec<f64>,
    pub windows: Vec<Window>,
    /// 20 log10 Σ_n ω_n mean|F*(ω_i T)| (thesis eq. 3.33–3.34), dB.
    pub scaled_magnitude_db: f64,
    /// 20 log10 Σ_n ω_n mean|A(ω_i)| of the unit-move command, dB.
    pub residual_magnitude_db: f64,
    pub solver: SolverReport,
    pub move_time: f64,
    pub profile: Profile,
    /// Desired motor trajectories at `sample_rate`; absent when `output.trajectory` is false.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trajectory: Option<MotorTrajectory>,
    /// The design's spectrum, when `output.spectrum` asked for it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spectrum: Option<Spectrum>,
    /// The design's sensitivity, when `output.sensitivity` asked for it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sensitivity: Option<Sensitivity>,
}
