//! What a request will cost, known from its fields before any work is done, and the budget
//! it must fit (issue 10: a 110-byte design request built a 604 MB response; a posted
//! profile's spectrum took 25 s).
//!
//! Four costs, each a count the work is proportional to:
//!
//! - **response values**: numbers in the result, for memory. A design holds
//!   `samples × (3 + 3 × joints)` (t, f and t of the trajectory, and each motor's
//!   acceleration, velocity and position), with `samples = sample_rate × move_time + 1`.
//! - **fit work**: `grid_points × harmonics × segments` per constrained fit (the QP's
//!   matrices and each cutting-plane round scale with it), times the solver's factor
//!   ([`solver_factor`]: clarabel costs far more than the active set), times `points ×
//!   fitted methods` in a sweep. One synchronous design has a budget of its own
//!   ([`Budget::design_fit_work`]), a sweep's whole budget is [`Budget::fit_work`].
//! - **spectrum work**: terms summed, `samples × frequencies` for a posted profile (each
//!   |A(ω)| sums over every sample) and `harmonics × segments × frequencies` for a design,
//!   where frequencies are `points + windows × (window_points + 201)`; a sensitivity's
//!   `harmonics × segments × modes × damping × points` (one transform per curve point).
//! - **simulation steps**: RK4 steps, `duration × controller rate × substeps`, times
//!   `points × methods` in a simulated sweep and `(samples + 1) × designs` in a robustness
//!   study.
//!
//! [`Budget::check_design`] and its siblings answer with an [`OverBudget`] that names the
//! fields, the cost and the budget. [`Budget::is_light`] says from the same counts whether a
//! synchronous request is cheap enough for the server's cheap lane. Pure: the server holds a [`Budget`] and maps the error
//! to a 422.

use serde::Serialize;
use thiserror::Error;

use crate::optimize::OptimizeRequest;
use crate::robot::{ControllerParams, SimulationParams};
use crate::robustness::RobustnessRequest;
use crate::shaping::{
    Basis, DesignRequest, Method, Modes, QpSolver, SensitivityRequest, SpectrumRequest,
};
use crate::study::SweepRequest;

/// The most a single request may cost; `Default` is what the server runs with.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Budget {
    /// Numbers in one response (8 bytes each in memory, about 20 as JSON text).
    pub response_values: f64,
    /// grid_points × harmonics × segments × the solver's factor, summed over every
    /// constrained fit of a request (a sweep's points and methods).
    pub fit_work: f64,
    /// The same for one synchronous design (`POST /api/design`, and the design of a
    /// spectrum, sensitivity, score or simulation): a few seconds at most.
    pub design_fit_work: f64,
    /// Samples (or harmonics) × frequencies of one spectrum; harmonics × segments × curve
    /// points of a sensitivity.
    pub spectrum_work: f64,
    /// RK4 steps of every simulation of a request.
    pub simulation_steps: f64,
    /// RK4 steps of a design's own simulation (`POST /api/design`'s `output.simulation`),
    /// answered synchronously rather than as a job.
    pub design_simulation_steps: f64,
    /// A synchronous request whose fit work, sampling and transform terms are each at most
    /// this runs in the cheap lane (never behind expensive work); past it, the expensive
    /// lane.
    pub light_work: f64,
    /// A job whose RK4 steps are at most this, and whose fit work is at most
    /// [`Budget::light_work`], runs in the jobs' cheap lane (its own queue and run slots,
    /// never behind long sweeps and studies); past either, the jobs' expensive lane.
    pub light_job_steps: f64,
}

impl Default for Budget {
    fn default() -> Self {
        Budget {
            // 32 MB of f64: a 2-joint design of 440 000 samples (220 s at 2 kHz).
            response_values: 4.0e6,
            // A 500-point sweep of three active-set fits at 20000 × 60 × 2: 3.6e9 (about
            // 2 min of CPU at the measured 3.6e-8 s per unit).
            fit_work: 4.0e9,
            // About 4 s: the active set's largest design (20000 × 60 × 16 = 1.9e7) fits,
            // clarabel on the whole 20000 × 60 grid (2.9e8, 10 s) does not.
            design_fit_work: 1.0e8,
            // A few seconds on one core.
            spectrum_work: 1.0e7,
            // 40 benchmark simulations (6 s at 2 kHz, 2 substeps) per point of a
            // 500-point sweep.
            simulation_steps: 5.0e8,
            // 10 benchmark simulations (24 000 steps each): a few tenths of a second, so a
            // design's answer never waits long for its robot figures.
            design_simulation_steps: 2.4e5,
            // Tens of milliseconds: the benchmark's l1 design (fit 4e4, sampling 8e4) and
            // its sensitivity (2.4e4) are light, clarabel fits and long spectra are not.
            light_work: 1.0e6,
            // 10 benchmark simulations, as a design's own: a few tenths of a second.
            light_job_steps: 2.4e5,
        }
    }
}

/// A request whose cost is over the budget: which fields make it, what it costs, the budget.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("{fields} = {cost:.4e} {what}, over the budget of {budget:.4e}; ask for less")]
pub struct OverBudget {
    /// The field most to blame (its path in the request), for the error's `field`.
    pub field: String,
    /// The product that makes the cost, in field names (`sample_rate × move_time × …`).
    pub fields: String,
    /// What is counted (`response values (samples × columns)`).
    pub what: &'static str,
    pub cost: f64,
    pub budget: f64,
}

fn check(
    cost: f64,
    budget: f64,
    field: &str,
    fields: String,
    what: &'static str,
) -> Result<(), OverBudget> {
    if cost <= budget {
        Ok(())
    } else {
        Err(OverBudget {
            field: field.to_string(),
            fields,
            what,
            cost,
            budget,
        })
    }
}

/// `parent.field`, or `field` at the top.
fn path(parent: &str, field: &str) -> String {
    if parent.is_empty() {
        field.to_string()
    } else {
        format!("{parent}.{field}")
    }
}

/// Samples of a design's profile and trajectory.
pub fn design_samples(d: &DesignRequest) -> f64 {
    (d.sample_rate * d.move_time).floor() + 1.0
}

/// Numbers in a design result: the sampled profile and trajectory dominate.
pub fn design_values(d: &DesignRequest) -> f64 {
    design_samples(d) * (3.0 + 3.0 * d.displacement.len() as f64)
}

/// Segments whose fit is solved (the ramped sinusoid is one).
fn segments(d: &DesignRequest) -> f64 {
    match d.basis {
        Basis::RampedSinusoid => 1.0,
        Basis::Versine => d.segments as f64,
    }
}

/// How many times the active set's cost one fit costs with `d`'s solver, per unit of
/// `grid_points × harmonics × segments`, as measured on the benchmark (docs/api.md, *The
/// budget*): clarabel by cutting planes about 10×; clarabel on the whole grid grows with
/// the QP, `grid_points × harmonics / 5000` (64× at 8000 × 40: 0.91 s against 0.015 s;
/// 240× at 20000 × 60: 10.2 s against 43 ms), at least 10×. An `l1` design at ρ = 0 goes
/// to clarabel whatever the solver.
pub fn solver_factor(d: &DesignRequest) -> f64 {
    let clarabel = d.solver == QpSolver::Clarabel || (d.method == Method::L1 && d.rho == 0.0);
    match (clarabel, d.cutting_planes) {
        (false, _) => 1.0,
        (true, true) => 10.0,
        (true, false) => (d.grid_points as f64 * d.harmonics as f64 / 5000.0).max(10.0),
    }
}

/// The fit work of one design: zero for the closed forms and comparators.
pub fn fit_work(d: &DesignRequest) -> f64 {
    if matches!(d.method, Method::ConstrainedL2 | Method::L1) {
        // Modes "robot" solve the design up to this many times (docs/method.md §4.4).
        let designs = match d.modes {
            Modes::FromRobot(_) => crate::robot::SEGMENT_MODES_MAX_DESIGNS as f64,
            _ => 1.0,
        };
        d.grid_points as f64 * d.harmonics as f64 * segments(d) * designs * solver_factor(d)
    } else {
        0.0
    }
}

/// What one design costs besides its fit: sampling its profile, `samples × harmonics ×
/// segments` terms.
fn sampling_work(d: &DesignRequest) -> f64 {
    design_samples(d) * d.harmonics as f64 * segments(d)
}

/// Transform terms of a spectrum ([`Budget::check_spectrum`]), with the field most to
/// blame and the product in field names; None without exactly one of design and profile.
fn spectrum_terms(r: &SpectrumRequest) -> Option<(f64, &'static str, &'static str)> {
    let (terms, field, name, windows, window_points) = match (&r.design, &r.profile) {
        (Some(d), None) => (
            d.harmonics as f64 * segments(d),
            "design.harmonics",
            "design.harmonics × segments",
            d.all_modes().len() as f64,
            d.window_points as f64,
        ),
        (None, Some(p)) => (
            p.t.len() as f64,
            "profile.t",
            "profile samples",
            r.modes.as_ref().map_or(2, Vec::len) as f64,
            crate::shaping::defaults::window_points() as f64,
        ),
        _ => return None,
    };
    let frequencies = r.points as f64 + windows * (window_points + 201.0);
    Some((terms * frequencies, field, name))
}

/// Transform terms of a sensitivity: one transform of `harmonics × segments` terms per
/// point of each (mode, damping) curve.
pub fn sensitivity_work(r: &SensitivityRequest) -> f64 {
    let curves = r.design.all_modes().len() as f64 * r.damping.len() as f64;
    r.design.harmonics as f64 * segments(&r.design) * curves * r.points as f64
}

/// RK4 steps of one simulation of a move that ends at `command_end`, as `robot::simulate`
/// will take them.
pub fn simulation_steps(
    controller: &ControllerParams,
    simulation: &SimulationParams,
    command_end: f64,
) -> f64 {
    let period = 1.0 / controller.sample_rate;
    let periods = (simulation.duration_for(command_end) * controller.sample_rate).round();
    let substeps = (period / simulation.step - 1e-9).ceil().max(1.0);
    periods * substeps
}

impl Budget {
    /// A design request (alone, or nested under `parent`, such as `design`).
    pub fn check_design(&self, d: &DesignRequest, parent: &str) -> Result<(), OverBudget> {
        check(
            design_values(d),
            self.response_values,
            &path(parent, "sample_rate"),
            format!(
                "{} × {} × (3 + 3 × {} joints)",
                path(parent, "sample_rate"),
                path(parent, "move_time"),
                d.displacement.len()
            ),
            "response values (samples × columns)",
        )?;
        check(
            fit_work(d),
            self.design_fit_work.min(self.fit_work),
            &path(parent, "grid_points"),
            format!(
                "{} × {} × segments × the solver's factor ({} for {}; × {} designs with modes \"robot\")",
                path(parent, "grid_points"),
                path(parent, "harmonics"),
                solver_factor(d),
                path(parent, "solver"),
                crate::robot::SEGMENT_MODES_MAX_DESIGNS
            ),
            "fit work (grid × harmonics; a larger fit is a sweep job's, or the active_set solver's)",
        )
    }

    /// True when work of these counts (fit work, sampling and transform terms) is cheap
    /// enough for the cheap lane: each at most [`Budget::light_work`].
    pub fn is_light(&self, works: &[f64]) -> bool {
        works.iter().all(|&w| w <= self.light_work)
    }

    /// The counts [`Budget::is_light`] weighs for a design: its fit and its sampling.
    pub fn design_works(d: &DesignRequest) -> [f64; 2] {
        [fit_work(d), sampling_work(d)]
    }

    /// The counts [`Budget::is_light`] weighs for a spectrum: its design's and its terms.
    pub fn spectrum_works(r: &SpectrumRequest) -> [f64; 3] {
        let [fit, sampling] = r.design.as_ref().map_or([0.0; 2], Budget::design_works);
        let terms = spectrum_terms(r).map_or(f64::INFINITY, |(t, _, _)| t);
        [fit, sampling, terms]
    }

    /// The counts [`Budget::is_light`] weighs for a sensitivity: its design's and its terms.
    pub fn sensitivity_works(r: &SensitivityRequest) -> [f64; 3] {
        let [fit, sampling] = Budget::design_works(&r.design);
        [fit, sampling, sensitivity_work(r)]
    }

    /// A calibration (docs/calibrate.md): impulse trains scored × PSD bins × test damping
    /// ratios, each term a vibration ratio, against the spectrum budget (the same kind of
    /// work: complex exponentials summed). Known once the spectrum is read.
    pub fn check_calibration(&self, c: &crate::calibrate::Calibration) -> Result<(), OverBudget> {
        let [evaluations, bins, ratios] = c.work_counts();
        check(
            c.work(),
            self.spectrum_work,
            "max_frequency_hz",
            format!(
                "{} shaper evaluations × {} PSD bins up to max_frequency_hz (a coarser PSD has \
                 fewer) × {} test_damping_ratios",
                evaluations, bins, ratios
            ),
            "vibration-ratio terms",
        )?;
        check(
            c.move_work(),
            self.spectrum_work,
            "move",
            format!(
                "fitted methods × samples of a move {}× the bang-bang's (20 per period of \
                 max_frequency_hz) × PSD bins × test_damping_ratios",
                crate::calibrate::FITTED_DURATION_ESTIMATE
            ),
            "residual terms",
        )
    }

    /// A spectrum request: its design's own cost, and the transforms of the spectrum.
    pub fn check_spectrum(&self, r: &SpectrumRequest) -> Result<(), OverBudget> {
        if let Some(d) = &r.design {
            self.check_design(d, "design")?;
        }
        // Neither or both: the core's own check says so.
        let Some((terms, field, name)) = spectrum_terms(r) else {
            return Ok(());
        };
        check(
            terms,
            self.spectrum_work,
            field,
            format!("{name} × (points + windows × (window_points + 201))"),
            "spectrum work (samples × frequencies)",
        )?;
        check(
            5.0 * r.points as f64,
            self.response_values,
            "points",
            "5 × points".into(),
            "response values",
        )
    }

    /// A sensitivity request: its design, its transforms (against the spectrum budget:
    /// the same kind of work, issue 20's 8.5 s sensitivity had none), and its curves.
    pub fn check_sensitivity(&self, r: &SensitivityRequest) -> Result<(), OverBudget> {
        self.check_design(&r.design, "design")?;
        check(
            sensitivity_work(r),
            self.spectrum_work,
            "points",
            "design.harmonics × segments × modes × damping × points".into(),
            "sensitivity work (transform terms)",
        )?;
        let curves = r.design.all_modes().len() as f64 * r.damping.len() as f64;
        check(
            2.0 * curves * r.points as f64,
            self.response_values,
            "points",
            "2 × modes × damping × points".into(),
            "response values",
        )
    }

    /// A simulation's design (if it has one); its own steps are bounded by the robot's
    /// `STEPS_MAX` and its output by `OUTPUT_POINTS_MAX`.
    pub fn check_simulation_design(&self, d: &DesignRequest) -> Result<(), OverBudget> {
        self.check_design(d, "design")
    }

    /// An optimisation: every simulation of its iterations (its RK4 steps at most, from
    /// [`OptimizeRequest::simulation_steps`]).
    pub fn check_optimize(&self, r: &OptimizeRequest) -> Result<(), OverBudget> {
        check(
            r.simulation_steps(),
            self.simulation_steps,
            "max_iterations",
            "max_iterations × robots × ((coefficients + 1) × short + 4 × whole simulation steps)"
                .into(),
            "RK4 steps",
        )
    }

    /// An optimisation's fit work (its start design) and RK4 steps.
    pub fn optimize_works(r: &OptimizeRequest) -> [f64; 2] {
        [fit_work(&r.design), r.simulation_steps()]
    }

    /// A robot simulation job's work: its RK4 steps (its move is designed before the job).
    pub fn simulation_works(r: &crate::robot::SimulationRequest) -> [f64; 2] {
        [
            0.0,
            simulation_steps(&r.controller, &r.simulation, r.command_end()),
        ]
    }

    /// A design's own simulation (`output.simulation` of `POST /api/design`, of a move that
    /// ends at `command_end`): its RK4 steps; a longer one is a `POST /api/simulate` job.
    pub fn check_design_simulation(
        &self,
        controller: &ControllerParams,
        simulation: &SimulationParams,
        command_end: f64,
    ) -> Result<(), OverBudget> {
        check(
            simulation_steps(controller, simulation, command_end),
            self.design_simulation_steps,
            "output.simulation.simulation.duration",
            "output.simulation: simulation.duration × controller.sample_rate × substeps (a \
             longer simulation is a POST /api/simulate job)"
                .into(),
            "RK4 steps",
        )
    }

    /// A sweep: every fit and every simulation of it together.
    pub fn check_sweep(&self, r: &SweepRequest) -> Result<(), OverBudget> {
        let [fit, steps] = Budget::sweep_works(r);
        check(
            fit,
            self.fit_work,
            "points",
            format!(
                "points × fitted methods × design.grid_points × design.harmonics × segments × the solver's factor ({})",
                solver_factor(&r.design)
            ),
            "fit work (grid × harmonics)",
        )?;
        check(
            steps,
            self.simulation_steps,
            "points",
            "points × methods × simulation steps (simulation.duration × controller.sample_rate × substeps)".into(),
            "RK4 steps",
        )
    }

    /// A sweep's fit work (points × fitted methods × one fit) and RK4 steps (points ×
    /// methods × one simulation's, when it simulates).
    pub fn sweep_works(r: &SweepRequest) -> [f64; 2] {
        let methods: Vec<Method> = r.methods.clone().unwrap_or_else(|| vec![r.design.method]);
        let points = r.points as f64;
        let fits = methods
            .iter()
            .filter(|m| matches!(m, Method::ConstrainedL2 | Method::L1))
            .count() as f64;
        let one_fit = fit_work(&DesignRequest {
            method: Method::L1,
            ..r.design.clone()
        });
        let steps = if r.simulate {
            let end = crate::shaping::trajectory_end(&r.design);
            points * methods.len() as f64 * simulation_steps(&r.controller, &r.simulation, end)
        } else {
            0.0
        };
        [points * fits * one_fit, steps]
    }

    /// True when a job of this fit work and these RK4 steps is cheap enough for the jobs'
    /// cheap lane: at most [`Budget::light_work`] and [`Budget::light_job_steps`].
    pub fn is_light_job(&self, [fit, steps]: [f64; 2]) -> bool {
        fit <= self.light_work && steps <= self.light_job_steps
    }
}

impl Budget {
    /// A robustness study (or a shard of `samples` of it): each design's own cost, and the
    /// RK4 steps of every simulation, (samples + 1 nominal) × designs × steps of one.
    pub fn check_robustness(&self, r: &RobustnessRequest, samples: u64) -> Result<(), OverBudget> {
        for (i, d) in r.designs.iter().enumerate() {
            self.check_design(d, &format!("designs[{i}]"))?;
        }
        check(
            Budget::robustness_steps(r, samples),
            self.simulation_steps,
            "samples",
            "(samples + 1) × designs × simulation steps (simulation.duration × controller.sample_rate × substeps)".into(),
            "RK4 steps",
        )
    }

    /// A robustness study's RK4 steps over `samples`: (samples + 1 nominal) × each design's
    /// simulation steps.
    fn robustness_steps(r: &RobustnessRequest, samples: u64) -> f64 {
        let designs: f64 = r
            .designs
            .iter()
            .map(|d| {
                simulation_steps(
                    &r.controller,
                    &r.simulation,
                    crate::shaping::trajectory_end(d),
                )
            })
            .sum();
        (samples as f64 + 1.0) * designs
    }

    /// A robustness study's fit work (each design fitted once) and RK4 steps.
    pub fn robustness_works(r: &RobustnessRequest) -> [f64; 2] {
        let fit = r.designs.iter().map(fit_work).sum();
        [fit, Budget::robustness_steps(r, r.samples as u64)]
    }
}
