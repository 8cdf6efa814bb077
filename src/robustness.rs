//! Monte-Carlo robustness over model uncertainty (docs/robustness.md): how each command
//! fares when the robot is not the nominal one — its stiffness 10 % off, its payload
//! heavier, its friction not the datasheet's.
//!
//! A [`RobustnessRequest`] names the commands (design requests, the comparators included),
//! the nominal robot, controller and simulation settings, the uncertain robot fields with
//! their distributions ([`Uncertainty`]), a sample count and a seed. Sample k draws every
//! uncertain field from (seed, k, field) alone ([`draw`], a counter-based SplitMix64), so a
//! study split into shards of any size gives the same per-sample table as the study in one
//! piece. [`run`] designs every command once, simulates it on the nominal robot and on every
//! sample (in parallel, reporting into a [`Progress`]), and summarises each command by
//! nearest-rank percentiles of a_rv, Δxy and t_s computed from the per-sample rows
//! ([`summarize`]), so the summary of merged shards equals the single run's bit for bit.
//! No HTTP here: the server runs this as a job, `cmdshape robustness` and `cmdshape batch`
//! call it directly.

use std::collections::BTreeMap;
use std::ops::Range;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::limits::{FieldError, OutOfRange, Valid, Validate};
use crate::progress::Progress;
use crate::robot::{
    self, ControllerParams, Metrics, RobotError, RobotParams, SimulationParams, SimulationRequest,
};
use crate::shaping::{DesignRequest, Designer, Method, MotorTrajectory, ShapingError, Solver};
use crate::study::StudyError;
use crate::table::{Column, Table, TableError, Tabular};

/// The limits of a robustness request's own fields (the designs take the design request's,
/// the robot, controller and simulation sections the robot's). Read by
/// [`RobustnessRequest::validate`], the OpenAPI document and `GET /api/defaults`.
pub mod limits {
    use crate::limits::{FieldLimit, count, items, number};

    /// The largest seed: 2⁵³ − 1, so a seed survives every JSON reader (a browser's numbers
    /// are doubles).
    pub const SEED_MAX: usize = (1 << 53) - 1;

    pub const DESIGNS: FieldLimit = items(
        "designs",
        1,
        16,
        None,
        "commands to compare, comparators included; each is simulated on every sample",
    );
    pub const SAMPLES: FieldLimit = count(
        "samples",
        "",
        1,
        1_000_000,
        Some(200.0),
        "Monte-Carlo draws of the robot; past 10⁴ shard the study (cmdshape batch, \
         scripts/robustness_dask.py)",
    );
    pub const SEED: FieldLimit = count(
        "seed",
        "",
        0,
        SEED_MAX,
        Some(0.0),
        "sample k draws from (seed, k) alone; at most 2⁵³ − 1 so JSON keeps it exact",
    );
    pub const UNCERTAINTY: FieldLimit = items(
        "uncertainty",
        1,
        super::UncertainField::ALL.len(),
        None,
        "uncertain robot fields, each once: p1 p2 p3 j3 j4 j5 j6 c1–c6 k5 k6 d1–d4",
    );
    pub const SPREAD_NORMAL: FieldLimit = number(
        "uncertainty.*.spread",
        "",
        (0.0, true),
        0.3,
        None,
        "normal: relative standard deviation σ, value = nominal × (1 + σ z); at 0.3 a \
         non-positive draw is 3.3 σ away (4e-4 of samples, reported as failed rows)",
    );
    pub const SPREAD_UNIFORM: FieldLimit = number(
        "uncertainty.*.spread",
        "",
        (0.0, true),
        0.9,
        None,
        "uniform: relative half-width s, value = nominal × (1 + s (2u − 1)); below 1 so a \
         positive field stays positive",
    );
    pub const SPREAD_LOGNORMAL: FieldLimit = number(
        "uncertainty.*.spread",
        "",
        (0.0, true),
        1.0,
        None,
        "lognormal: σ of ln(value / nominal), value = nominal × exp(σ z); the median is \
         the nominal",
    );
    /// Every limit of a robustness request's own fields.
    pub const ROBUSTNESS: [FieldLimit; 7] = [
        DESIGNS,
        SAMPLES,
        SEED,
        UNCERTAINTY,
        SPREAD_NORMAL,
        SPREAD_UNIFORM,
        SPREAD_LOGNORMAL,
    ];
}

/// A robot field that may be uncertain: the scalar parameters of thesis Table 2.1. The belt
/// ratio is not one (a design is made for the robot's ratio), nor are the torque limits and
/// link lengths (hardware facts, not identified parameters).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum UncertainField {
    P1,
    P2,
    P3,
    J3,
    J4,
    J5,
    J6,
    C1,
    C2,
    C3,
    C4,
    C5,
    C6,
    K5,
    K6,
    D1,
    D2,
    D3,
    D4,
}

impl UncertainField {
    /// Every field, in the order of its index in the draw (docs/robustness.md).
    pub const ALL: [UncertainField; 19] = {
        use UncertainField::*;
        [
            P1, P2, P3, J3, J4, J5, J6, C1, C2, C3, C4, C5, C6, K5, K6, D1, D2, D3, D4,
        ]
    };

    /// The field's API name (`k5`).
    pub fn name(self) -> &'static str {
        use UncertainField::*;
        match self {
            P1 => "p1",
            P2 => "p2",
            P3 => "p3",
            J3 => "j3",
            J4 => "j4",
            J5 => "j5",
            J6 => "j6",
            C1 => "c1",
            C2 => "c2",
            C3 => "c3",
            C4 => "c4",
            C5 => "c5",
            C6 => "c6",
            K5 => "k5",
            K6 => "k6",
            D1 => "d1",
            D2 => "d2",
            D3 => "d3",
            D4 => "d4",
        }
    }

    /// The field's index i in the draw's counter.
    fn index(self) -> u64 {
        self as u64
    }

    fn of(self, robot: &mut RobotParams) -> &mut f64 {
        use UncertainField::*;
        match self {
            P1 => &mut robot.p1,
            P2 => &mut robot.p2,
            P3 => &mut robot.p3,
            J3 => &mut robot.j3,
            J4 => &mut robot.j4,
            J5 => &mut robot.j5,
            J6 => &mut robot.j6,
            C1 => &mut robot.c1,
            C2 => &mut robot.c2,
            C3 => &mut robot.c3,
            C4 => &mut robot.c4,
            C5 => &mut robot.c5,
            C6 => &mut robot.c6,
            K5 => &mut robot.k5,
            K6 => &mut robot.k6,
            D1 => &mut robot.d1,
            D2 => &mut robot.d2,
            D3 => &mut robot.d3,
            D4 => &mut robot.d4,
        }
    }
}

/// The distribution of an uncertain field, relative to its nominal value.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum Distribution {
    /// nominal × (1 + spread × z), z standard normal: `spread` is the relative standard
    /// deviation.
    Normal,
    /// nominal × (1 + spread × (2u − 1)), u uniform on [0, 1): ± `spread` relative.
    Uniform,
    /// nominal × exp(spread × z): `spread` is σ of the logarithm, the median the nominal.
    Lognormal,
}

/// How one robot field is uncertain.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct Uncertainty {
    pub distribution: Distribution,
    /// Relative spread: σ (normal), half-width (uniform) or σ of the logarithm (lognormal).
    pub spread: f64,
}

impl Uncertainty {
    fn limit(&self) -> crate::limits::FieldLimit {
        match self.distribution {
            Distribution::Normal => limits::SPREAD_NORMAL,
            Distribution::Uniform => limits::SPREAD_UNIFORM,
            Distribution::Lognormal => limits::SPREAD_LOGNORMAL,
        }
    }

    /// The factor on the nominal value from the two uniforms of the draw (u1 in (0, 1],
    /// u2 in [0, 1)): Box–Muller z = √(−2 ln u1) cos(2π u2) for the normal ones.
    fn factor(&self, u1: f64, u2: f64) -> f64 {
        let z = || (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
        match self.distribution {
            Distribution::Normal => 1.0 + self.spread * z(),
            Distribution::Uniform => 1.0 + self.spread * (2.0 * u2 - 1.0),
            Distribution::Lognormal => (self.spread * z()).exp(),
        }
    }
}

/// The uncertain fields of a study, each once, in the order of [`UncertainField::ALL`]. Read
/// from a map keyed by field name, so an unknown name is an error that names it and lists
/// the accepted ones.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(try_from = "BTreeMap<String, Uncertainty>")]
pub struct Uncertainties(pub BTreeMap<UncertainField, Uncertainty>);

impl TryFrom<BTreeMap<String, Uncertainty>> for Uncertainties {
    type Error = String;

    fn try_from(named: BTreeMap<String, Uncertainty>) -> Result<Self, String> {
        named
            .into_iter()
            .map(|(name, u)| {
                UncertainField::ALL
                    .into_iter()
                    .find(|f| f.name() == name)
                    .map(|f| (f, u))
                    .ok_or_else(|| {
                        let names: Vec<&str> =
                            UncertainField::ALL.iter().map(|f| f.name()).collect();
                        format!(
                            "unknown uncertain field `{name}`: expected robot fields among {}",
                            names.join(", ")
                        )
                    })
            })
            .collect::<Result<_, _>>()
            .map(Uncertainties)
    }
}

impl std::ops::Deref for Uncertainties {
    type Target = BTreeMap<UncertainField, Uncertainty>;

    fn deref(&self) -> &Self::Target {
        &self.0
    }
}

/// A robustness study. `designs` and `uncertainty` are required; every other field has a
/// default (the robot module's sections, 200 samples, seed 0).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct RobustnessRequest {
    /// The commands compared (any method, comparators included), each designed once for the
    /// nominal robot's move.
    pub designs: Vec<DesignRequest>,
    /// The nominal robot; uncertain fields are drawn relative to its values.
    #[serde(default)]
    pub robot: RobotParams,
    #[serde(default)]
    pub controller: ControllerParams,
    #[serde(default)]
    pub simulation: SimulationParams,
    /// The uncertain robot fields (p1 p2 p3 j3–j6 c1–c6 k5 k6 d1–d4) and their
    /// distributions.
    #[cfg_attr(feature = "openapi", schema(value_type = BTreeMap<String, Uncertainty>))]
    pub uncertainty: Uncertainties,
    /// Monte-Carlo draws, 1..=10⁶.
    #[serde(
        default = "defaults::samples",
        deserialize_with = "crate::integral::deserialize"
    )]
    pub samples: usize,
    /// Seed of the draws, 0..=2⁵³ − 1.
    #[serde(default, deserialize_with = "crate::integral::deserialize")]
    pub seed: u64,
    /// Return the per-sample table (`rows`) too.
    #[serde(default)]
    pub per_sample: bool,
}

/// The defaults of a robustness request, each its field's in [`limits`].
pub mod defaults {
    pub fn samples() -> usize {
        const { super::limits::SAMPLES.required_default() as usize }
    }
}

/// Everything that stops a study: what stops any study's run ([`StudyError`]: a field out
/// of range, a cancel), or a design that fails, named by its place in `designs`.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum RobustnessError {
    /// A request field out of range (`field` is a path such as `samples`,
    /// `uncertainty.k5.spread` or `designs[1].rho`), or the caller's cancel.
    #[error(transparent)]
    Study(#[from] StudyError),
    /// A design failed (constraints that cannot all hold, a solver failure); `index` is its
    /// place in `designs`.
    #[error("designs[{index}]: {error}")]
    Design { index: usize, error: ShapingError },
    /// A design cannot be simulated on the nominal robot (its checks, or the simulation of
    /// the nominal robot itself: a study needs the nominal answer to compare against).
    #[error("designs[{index}] on the nominal robot: {error}")]
    Robot { index: usize, error: RobotError },
}

impl From<FieldError> for RobustnessError {
    fn from(e: FieldError) -> Self {
        StudyError::Field(e).into()
    }
}

impl From<OutOfRange> for RobustnessError {
    fn from(e: OutOfRange) -> Self {
        StudyError::from(e).into()
    }
}

impl RobustnessError {
    /// A value out of range of the study's own field `field`.
    fn invalid(field: &str, value: impl std::fmt::Display, expected: impl Into<String>) -> Self {
        StudyError::invalid(field, value, expected).into()
    }

    /// The request field at fault, if the error is about one.
    pub fn field(&self) -> Option<String> {
        match self {
            RobustnessError::Study(e) => e.field().map(str::to_string),
            RobustnessError::Design { index, error } => {
                error.field().map(|f| format!("designs[{index}].{f}"))
            }
            RobustnessError::Robot { index, error } => error.field().map(|f| match f {
                f if f.starts_with("design.") => {
                    format!("designs[{index}].{}", &f["design.".len()..])
                }
                f => f.to_string(),
            }),
        }
    }
}

impl RobustnessRequest {
    fn simulation_request(&self, design: &DesignRequest) -> SimulationRequest {
        SimulationRequest {
            robot: self.robot.clone(),
            controller: self.controller.clone(),
            simulation: self.simulation.clone(),
            ..SimulationRequest::from_design(design.clone())
        }
    }

    /// The robot of sample k: every uncertain field drawn ([`draw`]), the rest nominal.
    pub fn sample_robot(&self, k: u64) -> RobotParams {
        let mut robot = self.robot.clone();
        for (f, u) in self.uncertainty.iter() {
            let nominal = *f.of(&mut robot);
            *f.of(&mut robot) = nominal * draw(self.seed, k, *f, u);
        }
        robot
    }
}

/// A study ready to run ([`run`] and [`run_range`] take only a `Valid` one).
impl Validate for RobustnessRequest {
    type Error = RobustnessError;

    /// Check every field: the study's own, each design (its fields under `designs[i]`) and
    /// every check its simulation on the nominal robot will make. A drawn robot is checked
    /// per sample: one out of range is a failed row, not a failed study.
    fn validate(&self) -> Result<(), RobustnessError> {
        limits::DESIGNS.check_count_field(self.designs.len())?;
        limits::SAMPLES.check_count_field(self.samples)?;
        if self.seed > limits::SEED_MAX as u64 {
            return Err(RobustnessError::invalid(
                "seed",
                self.seed,
                limits::SEED.expected(),
            ));
        }
        limits::UNCERTAINTY.check_count_field(self.uncertainty.len())?;
        for (f, u) in self.uncertainty.iter() {
            u.limit()
                .check(&format!("uncertainty.{}.spread", f.name()), u.spread)?;
        }
        for (index, d) in self.designs.iter().enumerate() {
            d.validate().map_err(|e| match e {
                ShapingError::Field(f) => f.within(&format!("designs[{index}]")).into(),
                error => RobustnessError::Design { index, error },
            })?;
            self.simulation_request(d)
                .check()
                .map_err(|error| robot_error(index, error))?;
        }
        Ok(())
    }
}

/// A robot-layer error of design `index`, its design fields named under `designs[index]`.
fn robot_error(index: usize, error: RobotError) -> RobustnessError {
    match error {
        RobotError::Field(f) if f.field().starts_with("design.") => {
            let rest = f.field()["design.".len()..].to_string();
            RobustnessError::from(match f {
                FieldError::OutOfRange(mut e) => {
                    e.field = format!("designs[{index}].{rest}");
                    FieldError::OutOfRange(e)
                }
                FieldError::Rule { message, .. } => FieldError::Rule {
                    field: format!("designs[{index}].{rest}"),
                    message,
                },
            })
        }
        RobotError::Field(f) => f.into(),
        RobotError::Cancelled { .. } => StudyError::Cancelled.into(),
        error => RobustnessError::Robot { index, error },
    }
}

/// SplitMix64's finaliser (Steele, Lea, Flood 2014): a bijection of u64 that mixes every
/// input bit into every output bit.
fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// SplitMix64's step: the golden-ratio increment, then [`mix`].
fn splitmix(z: u64) -> u64 {
    mix(z.wrapping_add(0x9e37_79b9_7f4a_7c15))
}

/// The j-th 64-bit word (j = 0, 1) of field `f` in sample k of the stream `seed`:
/// splitmix(splitmix(seed) ⊕ (k · 64 + 2 i + j)), i the field's index. Distinct (k, i, j)
/// are distinct counters, and splitmix is a bijection, so no two draws of a study share a
/// word (k < 2⁵⁸).
fn word(seed: u64, k: u64, f: UncertainField, j: u64) -> u64 {
    splitmix(splitmix(seed) ^ ((k << 6) | (f.index() << 1) | j))
}

/// The factor on field `f`'s nominal value in sample k: a pure function of (seed, k, f) and
/// the distribution (docs/robustness.md). u1 = (w₀ >> 11 + 1) 2⁻⁵³ in (0, 1], u2 =
/// (w₁ >> 11) 2⁻⁵³ in [0, 1).
pub fn draw(seed: u64, k: u64, f: UncertainField, u: &Uncertainty) -> f64 {
    const ULP: f64 = 1.0 / (1u64 << 53) as f64;
    let u1 = ((word(seed, k, f, 0) >> 11) + 1) as f64 * ULP;
    let u2 = (word(seed, k, f, 1) >> 11) as f64 * ULP;
    u.factor(u1, u2)
}

/// The scored metrics of one simulation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Scored {
    /// Residual vibration a_rv (m/s²), thesis eq. 4.9–4.10.
    pub a_rv: f64,
    /// Residual end-point excursion Δxy (m), thesis eq. 4.11.
    pub delta_xy: f64,
    /// Settling time t_s after the move (s); a lower bound where `settled` is false.
    pub settling_time: f64,
    pub settled: bool,
}

impl From<&Metrics> for Scored {
    fn from(m: &Metrics) -> Self {
        Scored {
            a_rv: m.a_rv,
            delta_xy: m.delta_xy,
            settling_time: m.settling_time,
            settled: m.settled,
        }
    }
}

/// The per-sample table, columnar, one row per (sample, design), samples ascending and the
/// designs in request order within a sample. A row whose drawn robot is out of range or
/// whose simulation failed has `null` metrics and its reason in `error`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct SampleRows {
    pub sample: Vec<u64>,
    /// The design's index in `designs`.
    pub design: Vec<usize>,
    /// The drawn value of each uncertain field, by its name.
    pub drawn: BTreeMap<String, Vec<f64>>,
    pub a_rv: Vec<Option<f64>>,
    pub delta_xy: Vec<Option<f64>>,
    pub settling_time: Vec<Option<f64>>,
    pub settled: Vec<Option<bool>>,
    pub error: Vec<Option<String>>,
}

/// Nearest-rank statistics of one metric over the simulated samples: the p-th percentile
/// is the ⌈p n / 100⌉-th smallest of the n values (docs/robustness.md), always one of them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Percentiles {
    pub p5: f64,
    pub p50: f64,
    pub p95: f64,
    /// The values summed in sample order, over n.
    pub mean: f64,
    /// The largest value.
    pub worst: f64,
}

/// One command's robustness.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct DesignRobustness {
    /// Its index in `designs`.
    pub index: usize,
    pub method: Method,
    /// On the nominal robot.
    pub nominal: Scored,
    /// Samples simulated (drawn robot in range and simulation finished), and the rest.
    pub simulated: usize,
    pub failed: usize,
    /// Over the simulated samples; null if none was.
    #[cfg_attr(feature = "openapi", schema(required = true))]
    pub a_rv: Option<Percentiles>,
    #[cfg_attr(feature = "openapi", schema(required = true))]
    pub delta_xy: Option<Percentiles>,
    /// Settling times, an unsettled sample's lower bound included.
    #[cfg_attr(feature = "openapi", schema(required = true))]
    pub settling_time: Option<Percentiles>,
    /// Settled samples over simulated ones; null if none was.
    #[cfg_attr(feature = "openapi", schema(required = true))]
    pub fraction_settled: Option<f64>,
}

/// Where a result came from: enough to run it again and get the same table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Provenance {
    /// The cmdshape version that computed it.
    pub cmdshape_version: String,
    /// The draw: `splitmix64(splitmix64(seed) ^ (k << 6 | field index << 1 | j))`.
    pub rng: String,
    /// The percentile rule: `nearest rank, the ceil(p n / 100)-th smallest`.
    pub percentile: String,
    /// The request, as it was run.
    pub request: RobustnessRequest,
}

/// A study's (or a shard's) result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct RobustnessResult {
    /// The samples [k0, k1) this result covers: [0, samples) for a whole study.
    pub range: [u64; 2],
    pub designs: Vec<DesignRobustness>,
    /// The per-sample table, when `per_sample` was asked (always for a shard).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rows: Option<SampleRows>,
    pub provenance: Provenance,
}

/// The draw's description in [`Provenance::rng`].
pub const RNG: &str = "splitmix64(splitmix64(seed) ^ (k << 6 | field_index << 1 | j)); \
     u1 = ((w0 >> 11) + 1) 2^-53, u2 = (w1 >> 11) 2^-53; z = sqrt(-2 ln u1) cos(2 pi u2)";
/// The percentile rule in [`Provenance::percentile`].
pub const PERCENTILE: &str = "nearest rank: the ceil(p n / 100)-th smallest of the n values";

/// Run a whole study ([`run_range`] over [0, samples), the per-sample rows only if asked).
pub fn run(
    req: Valid<&RobustnessRequest>,
    progress: &Progress,
) -> Result<RobustnessResult, RobustnessError> {
    let mut r = run_range(req, 0..req.samples as u64, progress)?;
    if !req.per_sample {
        r.rows = None;
    }
    Ok(r)
}

/// Run the samples `range` of a study (a shard; `range` within [0, samples)), with its
/// per-sample rows. Each design is designed once and simulated on the nominal robot and on
/// every sample, the (sample, design) pairs in parallel over the cores. Its units in
/// `progress` are the simulations, added to the total before the first.
pub fn run_range(
    req: Valid<&RobustnessRequest>,
    range: Range<u64>,
    progress: &Progress,
) -> Result<RobustnessResult, RobustnessError> {
    check_range(&range, req.samples)?;
    let d = req.designs.len();
    progress.add_total((range.end - range.start + 1) * d as u64);
    let trajectories: Vec<MotorTrajectory> = req
        .designs
        .par_iter()
        .enumerate()
        .map(|(index, design)| {
            // Modes "robot" are the nominal robot's (docs/method.md §4.4).
            let mut design = design.clone();
            robot::resolve_segment_modes(
                &mut design,
                &req.robot,
                &req.controller,
                &Solver,
                progress,
            )
            .map_err(|e| robot_error(index, e.within("design")))?;
            Solver
                .trajectory(&design, progress)
                .map_err(|error| match error {
                    ShapingError::Cancelled => StudyError::Cancelled.into(),
                    error => RobustnessError::Design { index, error },
                })
        })
        .collect::<Result<_, _>>()?;
    // The nominal robot: a failure here is the study's.
    let nominal: Vec<Scored> = trajectories
        .par_iter()
        .enumerate()
        .map(|(index, t)| {
            let m =
                simulate_one(*req, t, &req.robot, progress).map_err(|e| robot_error(index, e))?;
            progress.advance(1);
            Ok(m)
        })
        .collect::<Result<_, RobustnessError>>()?;
    let robots: Vec<Draw> = range
        .clone()
        .map(|k| {
            let mut robot = req.sample_robot(k);
            let ok = robot.validate().map_err(|e| format!("drawn robot: {e}"));
            let values = req.uncertainty.keys().map(|f| *f.of(&mut robot)).collect();
            Draw {
                k,
                robot,
                ok,
                values,
            }
        })
        .collect();
    let cells: Vec<Option<Result<Scored, String>>> = (0..robots.len() * d)
        .into_par_iter()
        .map(|cell| {
            if progress.is_cancelled() {
                return None;
            }
            let Draw { robot, ok, .. } = &robots[cell / d];
            let r = match ok {
                Err(e) => Err(e.clone()),
                Ok(()) => match simulate_one(*req, &trajectories[cell % d], robot, progress) {
                    Err(RobotError::Cancelled { .. }) => return None,
                    r => r.map_err(|e| e.to_string()),
                },
            };
            progress.advance(1);
            Some(r)
        })
        .collect();
    if progress.is_cancelled() || cells.iter().any(Option::is_none) {
        return Err(StudyError::Cancelled.into());
    }
    let mut rows = SampleRows::default();
    let mut drawn: Vec<Vec<f64>> = vec![Vec::with_capacity(cells.len()); req.uncertainty.len()];
    for (cell, r) in cells.into_iter().flatten().enumerate() {
        let draw = &robots[cell / d];
        rows.sample.push(draw.k);
        rows.design.push(cell % d);
        for (column, v) in drawn.iter_mut().zip(&draw.values) {
            column.push(*v);
        }
        let s = r.as_ref().ok();
        rows.a_rv.push(s.map(|s| s.a_rv));
        rows.delta_xy.push(s.map(|s| s.delta_xy));
        rows.settling_time.push(s.map(|s| s.settling_time));
        rows.settled.push(s.map(|s| s.settled));
        rows.error.push(r.err());
    }
    rows.drawn = req
        .uncertainty
        .keys()
        .map(|f| f.name().to_string())
        .zip(drawn)
        .collect();
    Ok(RobustnessResult {
        range: [range.start, range.end],
        designs: summarize(*req, &nominal, &rows),
        rows: Some(rows),
        provenance: Provenance {
            cmdshape_version: env!("CARGO_PKG_VERSION").to_string(),
            rng: RNG.to_string(),
            percentile: PERCENTILE.to_string(),
            request: (*req).clone(),
        },
    })
}

/// Sample k's robot, whether it is in range, and its drawn values (in field order).
struct Draw {
    k: u64,
    robot: RobotParams,
    ok: Result<(), String>,
    values: Vec<f64>,
}

/// A shard's range must be [k0, k1) with k0 ≤ k1 ≤ samples.
pub fn check_range(range: &Range<u64>, samples: usize) -> Result<(), RobustnessError> {
    if range.start > range.end || range.end > samples as u64 {
        return Err(RobustnessError::invalid(
            "samples",
            format!("[{}, {})", range.start, range.end),
            format!("a range [k0, k1) with 0 <= k0 <= k1 <= study.samples = {samples}"),
        ));
    }
    Ok(())
}

/// One simulation of a designed trajectory on `robot`, cancelled with the study.
fn simulate_one(
    req: &RobustnessRequest,
    trajectory: &MotorTrajectory,
    robot: &RobotParams,
    progress: &Progress,
) -> Result<Scored, RobotError> {
    robot::simulate_trajectory_with(
        trajectory,
        robot,
        &req.controller,
        &req.simulation,
        &progress.part(),
    )
    .map(|r| Scored::from(&r.metrics))
}

/// Each design's summary from the per-sample rows (any rows of the study: a shard's, or
/// every shard's merged in sample order) and its nominal metrics.
pub fn summarize(
    req: &RobustnessRequest,
    nominal: &[Scored],
    rows: &SampleRows,
) -> Vec<DesignRobustness> {
    (0..req.designs.len())
        .map(|index| {
            let of = |col: &[Option<f64>]| -> Vec<f64> {
                rows.design
                    .iter()
                    .zip(col)
                    .filter(|(d, _)| **d == index)
                    .filter_map(|(_, v)| *v)
                    .collect()
            };
            let a_rv = of(&rows.a_rv);
            let settled = rows
                .design
                .iter()
                .zip(&rows.settled)
                .filter(|(d, s)| **d == index && **s == Some(true))
                .count();
            let all = rows.design.iter().filter(|d| **d == index).count();
            let n = a_rv.len();
            DesignRobustness {
                index,
                method: req.designs[index].method,
                nominal: nominal[index],
                simulated: n,
                failed: all - n,
                a_rv: percentiles(&a_rv),
                delta_xy: percentiles(&of(&rows.delta_xy)),
                settling_time: percentiles(&of(&rows.settling_time)),
                fraction_settled: (n > 0).then(|| settled as f64 / n as f64),
            }
        })
        .collect()
}

/// The nearest-rank percentiles, mean (summed in the order given) and largest of `values`;
/// `None` for no values.
pub fn percentiles(values: &[f64]) -> Option<Percentiles> {
    if values.is_empty() {
        return None;
    }
    let n = values.len();
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    // ⌈p n / 100⌉ in integers, at least 1.
    let rank = |p: usize| sorted[(p * n).div_ceil(100).max(1) - 1];
    Some(Percentiles {
        p5: rank(5),
        p50: rank(50),
        p95: rank(95),
        mean: values.iter().sum::<f64>() / n as f64,
        worst: sorted[n - 1],
    })
}

/// The per-sample table when the result has it (one row per sample and design: the drawn
/// values, the metrics, the error); otherwise one row per design with its summary.
impl Tabular for RobustnessResult {
    fn name(&self) -> &'static str {
        "robustness"
    }

    fn table(&self) -> Result<Table, TableError> {
        let seed = self.provenance.request.seed.to_string();
        // Integers as text: the number writer would add `.0`.
        let ints = |v: &mut dyn Iterator<Item = u64>| -> Vec<String> {
            v.map(|i| i.to_string()).collect()
        };
        let method = |i: usize| self.provenance.request.designs[i].method.name().to_string();
        if let Some(rows) = &self.rows {
            let mut t = Table::new()
                .text("seed", vec![seed; rows.sample.len()])
                .text("sample", ints(&mut rows.sample.iter().copied()))
                .text("design", ints(&mut rows.design.iter().map(|&d| d as u64)))
                .text("method", rows.design.iter().map(|&d| method(d)).collect());
            for (name, values) in &rows.drawn {
                t = t.num(name.clone(), values.clone());
            }
            t.push("a_rv_m_s2", Column::OptNum(rows.a_rv.clone()));
            t.push("delta_xy_m", Column::OptNum(rows.delta_xy.clone()));
            t.push(
                "settling_time_s",
                Column::OptNum(rows.settling_time.clone()),
            );
            t.push(
                "settled",
                Column::Text(
                    rows.settled
                        .iter()
                        .map(|s| s.map_or(String::new(), |s| s.to_string()))
                        .collect(),
                ),
            );
            t.push(
                "error",
                Column::Text(
                    rows.error
                        .iter()
                        .map(|e| e.clone().unwrap_or_default())
                        .collect(),
                ),
            );
            return Ok(t);
        }
        let n = self.designs.len();
        let mut t = Table::new()
            .text("seed", vec![seed; n])
            .text(
                "samples",
                vec![(self.range[1] - self.range[0]).to_string(); n],
            )
            .text(
                "design",
                ints(&mut self.designs.iter().map(|d| d.index as u64)),
            )
            .text(
                "method",
                self.designs.iter().map(|d| method(d.index)).collect(),
            )
            .text(
                "simulated",
                ints(&mut self.designs.iter().map(|d| d.simulated as u64)),
            )
            .text(
                "failed",
                ints(&mut self.designs.iter().map(|d| d.failed as u64)),
            );
        type Metric = fn(&DesignRobustness) -> (f64, Option<Percentiles>);
        let metrics: [(&str, &str, Metric); 3] = [
            ("a_rv", "m_s2", |d| (d.nominal.a_rv, d.a_rv)),
            ("delta_xy", "m", |d| (d.nominal.delta_xy, d.delta_xy)),
            ("settling_time", "s", |d| {
                (d.nominal.settling_time, d.settling_time)
            }),
        ];
        type Stat = fn(&Percentiles) -> f64;
        let stats: [(&str, Stat); 5] = [
            ("p5", |p| p.p5),
            ("p50", |p| p.p50),
            ("p95", |p| p.p95),
            ("mean", |p| p.mean),
            ("worst", |p| p.worst),
        ];
        for (name, unit, metric) in metrics {
            t = t.num(
                format!("{name}_nominal_{unit}"),
                self.designs.iter().map(|d| metric(d).0).collect(),
            );
            for (stat, get) in stats {
                t.push(
                    format!("{name}_{stat}_{unit}"),
                    Column::OptNum(
                        self.designs
                            .iter()
                            .map(|d| metric(d).1.as_ref().map(get))
                            .collect(),
                    ),
                );
            }
        }
        t.push(
            "fraction_settled",
            Column::OptNum(self.designs.iter().map(|d| d.fraction_settled).collect()),
        );
        Ok(t)
    }
}

/// The nominal robot is every design's machine: a design that states no `gear_ratio` takes
/// the robot's (its default included), and the robot never takes a design's, as several
/// designs could state several.
impl crate::robot::OneMachine for RobustnessRequest {
    fn share_belt_ratio(&mut self, stated: &crate::robot::StatedRatios) {
        let designs = self.designs.iter_mut().enumerate();
        crate::robot::share_belt_ratio(
            designs.map(|(i, d)| (d, stated.designs(i))),
            &mut self.robot,
            true,
        );
    }
}
