//! The design request: one serde type shared by the CLI and the REST API (docs/method.md §2).
//! Every field but `basis` and `method` defaults to the thesis' benchmark.

use serde::{Deserialize, Serialize};

use super::ShapingError;
use crate::limits::{FieldError, Validate};

crate::named::named_enum! {
    /// The basis whose harmonics build a shaped command (thesis eq. 3.9–3.12).
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
    #[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
    pub enum Basis {
        /// Ramped sinusoid, thesis eq. 3.9–3.11.
        RampedSinusoid = "ramped_sinusoid",
        /// Segmented versine, thesis eq. 3.12.
        Versine = "versine",
    }
}

crate::named::named_enum! {
    /// How a command is designed, by its name in a request: the three fits (thesis eq. 3.5–3.8,
    /// 3.27–3.29) and the comparators (docs/validation.md). [`Method::kind`] tells the two apart.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
    #[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
    pub enum Method {
        /// Thesis eq. 3.5–3.8: unconstrained L2 fit, normalised by its continuous peak.
        ClosedForm = "closed_form",
        /// L2 fit with the box −1 ≤ f* ≤ 1 on the grid (a QP).
        ConstrainedL2 = "constrained_l2",
        /// Thesis eq. 3.27–3.29: L1 fit with the box (a QP).
        L1 = "l1",
        /// The unshaped bang-bang.
        BangBang = "bang_bang",
        /// A quintic (minimum-jerk) rest-to-rest polynomial.
        Polynomial = "polynomial",
        /// Zero-vibration input shaper on a shortened bang-bang.
        Zv = "zv",
        /// Zero-vibration-derivative input shaper.
        Zvd = "zvd",
        /// Extra-insensitive input shaper.
        Ei = "ei",
        /// Modified ZV: three impulses over 0.75 T_d (docs/calibrate.md).
        Mzv = "mzv",
        /// Two-hump extra-insensitive shaper: four impulses over 1.5 T_d (docs/calibrate.md).
        TwoHumpEi = "2hump_ei",
        /// Three-hump extra-insensitive shaper: five impulses over 2 T_d (docs/calibrate.md).
        ThreeHumpEi = "3hump_ei",
        /// Explicit coefficients of the basis (`coefficients`), taken as they are: a command
        /// saved from an optimisation (docs/optimize.md) or from another tool.
        Given = "given",
    }
}

/// What a [`Method`] is: a fitted design, solved over the basis, or a comparator, a
/// reference command built without a fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MethodKind {
    Fitted(FitMethod),
    Comparator(Comparator),
    /// Explicit coefficients (`"method": "given"`): neither fitted nor a comparator.
    Given,
}

/// The fitted designs (thesis eq. 3.5–3.8, 3.27–3.29).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FitMethod {
    /// Thesis eq. 3.5–3.8.
    ClosedForm,
    /// The L2 fit with the box.
    ConstrainedL2,
    /// Thesis eq. 3.27–3.29.
    L1,
}

/// The comparators (docs/validation.md): commands a design is measured against.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Comparator {
    BangBang,
    Polynomial,
    /// An impulse shaper convolved with a shortened bang-bang.
    Shaper(Shaper),
}

/// The impulse shapers (input shaping, thesis ref. [11]; docs/calibrate.md), each a train of impulses per mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Shaper {
    Zv,
    Zvd,
    Ei,
    Mzv,
    TwoHumpEi,
    ThreeHumpEi,
}

impl Shaper {
    /// The shaper's duration for one mode, in damped periods T_d = 2π/(ω√(1−ζ²)): its last
    /// impulse's time over T_d (docs/method.md §5; [`super::shaper`]). Convolved over the
    /// distinct modes, the durations add up, and a sum ≥ the move time is refused.
    pub const fn periods(self) -> f64 {
        match self {
            Shaper::Zv => 0.5,
            Shaper::Mzv => 0.75,
            Shaper::Zvd | Shaper::Ei => 1.0,
            Shaper::TwoHumpEi => 1.5,
            Shaper::ThreeHumpEi => 2.0,
        }
    }

    /// True for the shapers whose impulses depend on the tolerance V (`ei_tolerance`): EI and
    /// the hump EIs.
    pub const fn uses_ei_tolerance(self) -> bool {
        matches!(self, Shaper::Ei | Shaper::TwoHumpEi | Shaper::ThreeHumpEi)
    }

    /// Impulses of the shaper for one mode.
    pub const fn impulses(self) -> usize {
        match self {
            Shaper::Zv => 2,
            Shaper::Zvd | Shaper::Ei | Shaper::Mzv => 3,
            Shaper::TwoHumpEi => 4,
            Shaper::ThreeHumpEi => 5,
        }
    }
}

impl Method {
    /// Fitted or comparator, and which.
    pub const fn kind(self) -> MethodKind {
        use {Comparator as C, FitMethod as F, MethodKind as K};
        match self {
            Method::ClosedForm => K::Fitted(F::ClosedForm),
            Method::ConstrainedL2 => K::Fitted(F::ConstrainedL2),
            Method::L1 => K::Fitted(F::L1),
            Method::BangBang => K::Comparator(C::BangBang),
            Method::Polynomial => K::Comparator(C::Polynomial),
            Method::Zv => K::Comparator(C::Shaper(Shaper::Zv)),
            Method::Zvd => K::Comparator(C::Shaper(Shaper::Zvd)),
            Method::Ei => K::Comparator(C::Shaper(Shaper::Ei)),
            Method::Mzv => K::Comparator(C::Shaper(Shaper::Mzv)),
            Method::TwoHumpEi => K::Comparator(C::Shaper(Shaper::TwoHumpEi)),
            Method::ThreeHumpEi => K::Comparator(C::Shaper(Shaper::ThreeHumpEi)),
            Method::Given => K::Given,
        }
    }

    /// True for the three fitted designs, false for the comparators and given coefficients.
    pub const fn is_fit(self) -> bool {
        matches!(self.kind(), MethodKind::Fitted(_))
    }

    /// True for the commands that are not sums of the basis' harmonics (the bang-bang, the
    /// polynomial, the impulse shapers): `harmonics` does not shape them, and `grid_points`
    /// only counts the points their fit to the bang-bang is reported on.
    pub const fn is_comparator(self) -> bool {
        matches!(self.kind(), MethodKind::Comparator(_))
    }

    /// True for the fits that take the hard caps `max_scale` and `max_window_magnitude`
    /// (constrained L2 and L1, thesis §3.3–3.4); a cap on any other method is refused.
    pub const fn takes_caps(self) -> bool {
        matches!(self, Method::ConstrainedL2 | Method::L1)
    }

    /// The impulse shaper, for the shaper comparators.
    pub const fn shaper(self) -> Option<Shaper> {
        match self.kind() {
            MethodKind::Comparator(Comparator::Shaper(s)) => Some(s),
            _ => None,
        }
    }

    /// True for the impulse shapers (on a shortened bang-bang).
    pub const fn is_shaper(self) -> bool {
        self.shaper().is_some()
    }
}

crate::named::named_enum! {
    /// The solver of the constrained QPs (`constrained_l2`, `l1`).
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
    #[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
    pub enum QpSolver {
        /// Goldfarb–Idnani dual active set, warm-started along ρ (ρ = 0 `l1` goes to clarabel).
        #[default]
        ActiveSet = "active_set",
        /// Clarabel's interior point (the verifier), by cutting planes unless `cutting_planes`
        /// is false.
        Clarabel = "clarabel",
    }
}

/// Mode frequencies (rad/s): one list for every segment, or (versine) one list per segment,
/// or `"robot"`: filled from the robot at each segment's configuration along the move
/// (docs/method.md §4.4) by `robot::resolve_segment_modes` before the design.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(untagged)]
pub enum Modes {
    Shared(Vec<f64>),
    PerSegment(Vec<Vec<f64>>),
    FromRobot(ModesSource),
}

/// Read as the untagged forms are, with an error that names all three (serde's own says
/// only that no variant matched).
impl<'de> Deserialize<'de> for Modes {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Form {
            Shared(Vec<f64>),
            PerSegment(Vec<Vec<f64>>),
            FromRobot(ModesSource),
        }
        Ok(
            match Form::deserialize(d).map_err(|_| {
                serde::de::Error::custom(
                    "expected a list of mode frequencies (rad/s), one such list per versine \
                 segment, or \"robot\"",
                )
            })? {
                Form::Shared(m) => Modes::Shared(m),
                Form::PerSegment(l) => Modes::PerSegment(l),
                Form::FromRobot(s) => Modes::FromRobot(s),
            },
        )
    }
}

crate::named::named_enum! {
    /// Where a design's modes come from when they are not listed.
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    #[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
    pub enum ModesSource {
        /// The robot's two link modes at each segment's mid-time configuration.
        Robot = "robot",
    }
}

/// A design request. Units: rad/s for `modes`, s for `move_time`, link rad for `displacement`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct DesignRequest {
    pub basis: Basis,
    pub method: Method,
    /// Number of harmonics L, 1..=60.
    #[serde(
        default = "defaults::harmonics",
        deserialize_with = "crate::integral::deserialize"
    )]
    pub harmonics: usize,
    /// Weighting factor ρ of the frequency penalty, 0..=1e6 (docs/method.md §2.2).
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
    #[serde(
        default = "defaults::window_points",
        deserialize_with = "crate::integral::deserialize"
    )]
    pub window_points: usize,
    /// Grid points N (per segment), 8L..=20000.
    #[serde(
        default = "defaults::grid_points",
        deserialize_with = "crate::integral::deserialize"
    )]
    pub grid_points: usize,
    /// Versine segments n_seg, even, 2..=16.
    #[serde(
        default = "defaults::segments",
        deserialize_with = "crate::integral::deserialize"
    )]
    pub segments: usize,
    /// Link displacement of each joint (rad); motor displacement = gear_ratio × this.
    #[serde(default = "defaults::displacement")]
    pub displacement: Vec<f64>,
    /// Belt ratio r between motor and link, (0, 1000]; absent in a request with a robot:
    /// the robot's (docs/api.md *One belt ratio*).
    #[serde(default = "defaults::gear_ratio")]
    pub gear_ratio: f64,
    /// Optional hard cap on G (peak acceleration / bang-bang acceleration), (1, 1e6].
    #[serde(default)]
    pub max_scale: Option<f64>,
    /// Optional hard cap ε on |F*(W_i)| at every penalised frequency, > 0.
    #[serde(default)]
    pub max_window_magnitude: Option<f64>,
    /// Rate (Hz) at which the profile and trajectories are sampled, 10..=100000.
    #[serde(default = "defaults::sample_rate")]
    pub sample_rate: f64,
    /// Design damping ratio ζ of the input shapers, [0, 0.9].
    #[serde(default = "defaults::damping")]
    pub damping: f64,
    /// Vibration tolerance V of the EI shaper, (0, 0.25].
    #[serde(default = "defaults::ei_tolerance")]
    pub ei_tolerance: f64,
    /// The QP solver: `active_set` (default) or `clarabel` (the verifier).
    #[serde(default)]
    pub solver: QpSolver,
    /// With `"solver": "clarabel"`: solve by cutting planes (default). `false` puts every
    /// box row of the grid into one QP: slower, the same optimum; kept to verify and
    /// benchmark the former. The active-set method always takes every row.
    #[serde(default = "defaults::cutting_planes")]
    pub cutting_planes: bool,
    /// With `"method": "given"` (and only then): the coefficients B*, `harmonics` of them
    /// (ramped sinusoid; versine, every segment alike) or `segments × harmonics` (versine,
    /// segment after segment).
    #[serde(default)]
    pub coefficients: Option<Vec<f64>>,
}

/// The benchmark defaults (thesis ch. 3–4; docs/method.md §3.1, §4.3): each number is its field's
/// `default` in [`limits`], so the request, `GET /api/defaults` and the CLI cannot disagree.
pub mod defaults {
    use super::Modes;
    use super::limits;

    pub fn harmonics() -> usize {
        const { limits::HARMONICS.required_default() as usize }
    }
    pub fn rho() -> f64 {
        const { limits::RHO.required_default() }
    }
    pub fn move_time() -> f64 {
        const { limits::MOVE_TIME.required_default() }
    }
    pub fn modes() -> Modes {
        Modes::Shared(mode_list())
    }
    /// The thesis robot's modes (rad/s) at the identification configuration.
    pub fn mode_list() -> Vec<f64> {
        vec![3.79, 15.3]
    }
    pub fn window() -> f64 {
        const { limits::WINDOW.required_default() }
    }
    pub fn window_points() -> usize {
        const { limits::WINDOW_POINTS.required_default() as usize }
    }
    pub fn grid_points() -> usize {
        const { limits::GRID_POINTS.required_default() as usize }
    }
    pub fn segments() -> usize {
        const { limits::SEGMENTS.required_default() as usize }
    }
    /// Every joint of the benchmark's two moves by the same displacement.
    pub fn displacement() -> Vec<f64> {
        vec![const { limits::DISPLACEMENT.required_default() }; 2]
    }
    pub fn gear_ratio() -> f64 {
        const { limits::GEAR_RATIO.required_default() }
    }
    pub fn sample_rate() -> f64 {
        const { limits::SAMPLE_RATE.required_default() }
    }
    pub fn damping() -> f64 {
        const { limits::DAMPING.required_default() }
    }
    pub fn ei_tolerance() -> f64 {
        const { limits::EI_TOLERANCE.required_default() }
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
            damping: defaults::damping(),
            ei_tolerance: defaults::ei_tolerance(),
            solver: QpSolver::ActiveSet,
            cutting_planes: true,
            coefficients: None,
        }
    }
}

/// The limits of the design, spectrum and sensitivity request fields ([`crate::limits`]).
pub mod limits {
    use crate::limits::{FieldLimit, count, items, number};

    const OPEN: bool = true;
    const CLOSED: bool = false;

    pub const HARMONICS: FieldLimit = count(
        "harmonics",
        "",
        1,
        60,
        Some(20.0),
        "L; past 60 the basis functions are ill-conditioned on the grid",
    );
    pub const RHO: FieldLimit = number(
        "rho",
        "",
        (0.0, CLOSED),
        // Past 1e6 the penalty outweighs the fit by more than 10⁶ and no fit is usable
        // (docs/method.md §2.2): the ramped-sinusoid fits move backwards (Σ B* < 0: 60
        // harmonics from 1e7, 20 from 1e8), the versine's Γ is in the hundreds at 1e6 and
        // jumps without order past it (18 797 at 1e7, 3 693 at 1e9), and `l1`'s QP does not
        // settle (the active set's proximal rounds run out, clarabel stops with stationarity
        // residuals of 1e-3..0.7).
        1e6,
        // The least simulated a_rv of an `l1` sweep of the benchmark (ρ 1e-3..10, 25 points,
        // every robot effect on; docs/validation.md): a_rv 0.11 m/s², settled 0.44 s after
        // the move. At the former 0.01 the move left 1.26 m/s², not settled by 6 s.
        Some(0.5),
        "weighting factor; useful range about 1e-3..10; past 1e6 no fit is usable",
    );
    pub const MOVE_TIME: FieldLimit = number(
        "move_time",
        "s",
        (1e-3, CLOSED),
        60.0,
        Some(2.0),
        "T of the whole move, from 1 ms (a printer's shortest move is tens of ms; far below \
         it the spectrum and sensitivity of the move overflow) to a minute (past any robot or \
         printer move; at the highest sample_rate, 1.2e6 samples)",
    );
    pub const MODES: FieldLimit = items(
        "modes",
        1,
        8,
        None,
        "mode frequencies per list; each is a window of the QP",
    );
    pub const MODE: FieldLimit = number(
        "modes[]",
        "rad/s",
        (1e-3, CLOSED),
        1e6,
        None,
        "a natural frequency, from 1e-3 rad/s (a period of 100 min, ten times the longest \
         move; far below it a sensitivity's residual 4 / (T ω_d) overflows); default [3.79, \
         15.3], the benchmark robot's",
    );
    pub const WINDOW: FieldLimit = number(
        "window",
        "",
        (0.0, OPEN),
        0.5,
        Some(0.1),
        "half-width of each window as a fraction of its mode; wider windows overlap",
    );
    pub const WINDOW_POINTS: FieldLimit = count(
        "window_points",
        "",
        1,
        101,
        Some(11.0),
        "penalised frequencies per window",
    );
    pub const GRID_POINTS: FieldLimit = count(
        "grid_points",
        "",
        8,
        20_000,
        Some(2000.0),
        "N per segment, at least 8 × harmonics so the grid resolves every harmonic (a \
         comparator's, the points its fit is reported on, only its range)",
    );
    pub const SEGMENTS: FieldLimit = count(
        "segments",
        "",
        2,
        16,
        Some(2.0),
        "versine segments, even so the move is symmetric",
    );
    pub const JOINTS: FieldLimit =
        items("displacement", 1, 8, None, "joints moved; the robot has 2");
    pub const DISPLACEMENT: FieldLimit = number(
        "displacement[]",
        "rad",
        (-100.0, CLOSED),
        100.0,
        Some(1.2),
        "link displacement of a joint; default 1.2 for each of 2 joints",
    );
    pub const GEAR_RATIO: FieldLimit = number(
        "gear_ratio",
        "",
        (1e-3, CLOSED),
        1000.0,
        Some(5.0),
        "belt ratio motor : link, from 1/1000 to 1000 (the robot's range)",
    );
    pub const MAX_SCALE: FieldLimit = number(
        "max_scale",
        "",
        (1.0, OPEN),
        1e6,
        None,
        "hard cap on G = peak / bang-bang acceleration (constrained_l2, l1); none by default; \
         more than 1: the bang-bang is the one move of its time with G = 1 (the least peak), \
         which no sum of smooth harmonics is",
    );
    pub const MAX_WINDOW_MAGNITUDE: FieldLimit = number(
        "max_window_magnitude",
        "",
        (0.0, OPEN),
        1e6,
        None,
        "hard cap on |F*(W_i)| (constrained_l2, l1); none by default",
    );
    pub const SAMPLE_RATE: FieldLimit = number(
        "sample_rate",
        "Hz",
        (10.0, CLOSED),
        20_000.0,
        Some(2000.0),
        "of the sampled profile and trajectories; 20 kHz is past a motion controller's \
         command rate (the thesis' is 2 kHz)",
    );
    pub const DAMPING: FieldLimit = number(
        "damping",
        "",
        (0.0, CLOSED),
        0.9,
        Some(0.0),
        "design ζ of the input shapers",
    );
    pub const EI_TOLERANCE: FieldLimit = number(
        "ei_tolerance",
        "",
        (0.0, OPEN),
        0.25,
        Some(0.05),
        "vibration tolerance V of the EI shaper",
    );

    /// `"method": "given"`: the explicit coefficients, their count and each value.
    pub const COEFFICIENTS: FieldLimit = items(
        "coefficients",
        1,
        960,
        None,
        "method given: harmonics (ramped sinusoid, or versine shared by every segment) or \
         segments × harmonics (versine, segment after segment)",
    );
    pub const COEFFICIENT: FieldLimit = number(
        "coefficients[]",
        "",
        (-1e6, CLOSED),
        1e6,
        None,
        "method given: one coefficient B*_l; designs have |B*| below about 10",
    );

    /// Every limit of a design request.
    pub const DESIGN: [FieldLimit; 19] = [
        HARMONICS,
        RHO,
        MOVE_TIME,
        MODES,
        MODE,
        WINDOW,
        WINDOW_POINTS,
        GRID_POINTS,
        SEGMENTS,
        JOINTS,
        DISPLACEMENT,
        GEAR_RATIO,
        MAX_SCALE,
        MAX_WINDOW_MAGNITUDE,
        SAMPLE_RATE,
        DAMPING,
        EI_TOLERANCE,
        COEFFICIENTS,
        COEFFICIENT,
    ];

    /// `POST /api/spectrum`: the frequency axis, and a posted profile (its window and mode
    /// list take [`WINDOW`], [`MODES`] and [`MODE`]).
    pub const OMEGA_MAX: FieldLimit = number(
        "omega_max",
        "rad/s",
        (0.0, OPEN),
        10_000.0,
        Some(60.0),
        "highest frequency of the spectrum",
    );
    pub const SPECTRUM_POINTS: FieldLimit = count(
        "points",
        "",
        16,
        20_001,
        Some(1201.0),
        "frequencies from 0 to omega_max",
    );
    pub const PROFILE_SAMPLES: FieldLimit = items(
        "profile.t",
        2,
        2_000_000,
        None,
        "samples of a posted profile; profile.a has as many",
    );
    pub const PROFILE_TIME: FieldLimit = number(
        "profile.t[]",
        "s",
        (-crate::shaping::PROFILE_TIME_MAX, CLOSED),
        crate::shaping::PROFILE_TIME_MAX,
        None,
        "times, increasing by at least 1e-9 s: shorter steps make the slopes overflow",
    );
    pub const PROFILE_ACCELERATION: FieldLimit = number(
        "profile.a[]",
        "",
        (-crate::shaping::PROFILE_ACCELERATION_MAX, CLOSED),
        crate::shaping::PROFILE_ACCELERATION_MAX,
        None,
        "accelerations, small enough that the double integral stays finite",
    );
    /// Every limit of a spectrum request's own fields.
    pub const SPECTRUM: [FieldLimit; 5] = [
        OMEGA_MAX,
        SPECTRUM_POINTS,
        PROFILE_SAMPLES,
        PROFILE_TIME,
        PROFILE_ACCELERATION,
    ];

    /// `POST /api/sensitivity`: the ratio range (ratio_min < ratio_max), its points, the
    /// damping ratios and the tolerance.
    pub const RATIO_MIN: FieldLimit = number(
        "ratio_min",
        "",
        (1e-3, CLOSED),
        10.0,
        Some(0.5),
        "lowest ω / ω_design, below ratio_max; from 1e-3, where the residual 4 / (T ω_d) of \
         the slowest mode and shortest move stays finite",
    );
    pub const RATIO_MAX: FieldLimit = number(
        "ratio_max",
        "",
        (1e-3, OPEN),
        10.0,
        Some(1.5),
        "highest ω / ω_design, above ratio_min",
    );
    pub const SENSITIVITY_POINTS: FieldLimit = count(
        "points",
        "",
        2,
        2001,
        Some(201.0),
        "ratios from ratio_min to ratio_max",
    );
    pub const DAMPINGS: FieldLimit = items(
        "damping",
        1,
        8,
        None,
        "damping ratios, one curve per mode and damping; default [0, 0.05, 0.1]",
    );
    pub const DAMPING_RATIO: FieldLimit = number(
        "damping[]",
        "",
        (0.0, CLOSED),
        0.9,
        None,
        "ζ of the mode, with ζ·ω·T ≤ 600 so the decay stays representable",
    );
    pub const TOLERANCE: FieldLimit = number(
        "tolerance",
        "rad/rad",
        (0.0, OPEN),
        1e3,
        Some(0.01),
        "residual amplitude tolerated, of the mode per rad moved",
    );
    /// Every limit of a sensitivity request's own fields.
    pub const SENSITIVITY: [FieldLimit; 6] = [
        RATIO_MIN,
        RATIO_MAX,
        SENSITIVITY_POINTS,
        DAMPINGS,
        DAMPING_RATIO,
        TOLERANCE,
    ];

    /// The points of a report's profile when a request's `output` sets them
    /// ([`crate::shaping::Output`]).
    pub const PROFILE_POINTS: FieldLimit = count(
        "profile_points",
        "",
        2,
        20_001,
        None,
        "output: the profile evaluated at this many evenly spaced times, both ends included; \
         a chart needs no more than its width in pixels; none (the sample_rate grid) by default",
    );

    /// Every limit of a request's `output`.
    pub const OUTPUT: [FieldLimit; 1] = [PROFILE_POINTS];

    /// grid_points ≥ this × harmonics.
    pub const GRID_POINTS_PER_HARMONIC: usize = 8;
    /// The most samples a move has: the longest move at the highest rate (sample_rate ×
    /// move_time at both ranges' tops, a minute at 20 kHz).
    pub const SAMPLES_MAX: f64 = SAMPLE_RATE.max * MOVE_TIME.max;
    pub const RHO_MAX: f64 = RHO.max;
}

fn check_modes(field: &str, modes: &[f64]) -> Result<(), ShapingError> {
    limits::MODES.check_count(field, modes.len())?;
    for (i, &w) in modes.iter().enumerate() {
        limits::MODE.check(&format!("{field}[{i}]"), w)?;
    }
    Ok(())
}

impl DesignRequest {
    /// Check every field against its documented range (docs/method.md §2; the limits above).
    /// Modes `"robot"` pass here, as a request's check comes before the route fills them
    /// (docs/method.md §4.4); a solve takes a [`Valid`] request, whose check refuses them.
    pub fn validate(&self) -> Result<(), ShapingError> {
        use limits::*;
        HARMONICS.check_count("harmonics", self.harmonics)?;
        RHO.check("rho", self.rho)?;
        MOVE_TIME.check("move_time", self.move_time)?;
        WINDOW.check("window", self.window)?;
        WINDOW_POINTS.check_count("window_points", self.window_points)?;
        GRID_POINTS.check_count("grid_points", self.grid_points)?;
        // A comparator has no harmonics for the grid to resolve.
        if !self.method.is_comparator()
            && self.grid_points < GRID_POINTS_PER_HARMONIC * self.harmonics
        {
            return Err(ShapingError::invalid(
                "grid_points",
                self.grid_points,
                format!(
                    "an integer in {}..={} (at least {GRID_POINTS_PER_HARMONIC} × harmonics for \
                     method {})",
                    GRID_POINTS_PER_HARMONIC * self.harmonics,
                    GRID_POINTS.max,
                    self.method.name()
                ),
            ));
        }
        SEGMENTS.check_count("segments", self.segments)?;
        if self.segments % 2 != 0 {
            return Err(ShapingError::invalid(
                "segments",
                self.segments,
                format!("an even integer in {}", SEGMENTS.range()),
            ));
        }
        match &self.modes {
            Modes::Shared(m) => check_modes("modes", m)?,
            Modes::PerSegment(lists) => {
                if self.basis != Basis::Versine
                    || !(self.method.is_fit() || self.method == Method::Given)
                {
                    return Err(ShapingError::Field(FieldError::Rule {
                        field: "modes".into(),
                        message: "expected a single list of modes: per-segment lists are for \
                                  versine fits (and their given coefficients); got one list per \
                                  segment"
                            .into(),
                    }));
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
            Modes::FromRobot(_) => {}
        }
        JOINTS.check_count("displacement", self.displacement.len())?;
        for (i, &d) in self.displacement.iter().enumerate() {
            DISPLACEMENT.check(&format!("displacement[{i}]"), d)?;
        }
        GEAR_RATIO.check("gear_ratio", self.gear_ratio)?;
        if let Some(g) = self.max_scale {
            MAX_SCALE.check("max_scale", g)?;
        }
        if let Some(e) = self.max_window_magnitude {
            MAX_WINDOW_MAGNITUDE.check("max_window_magnitude", e)?;
        }
        if (self.max_scale.is_some() || self.max_window_magnitude.is_some())
            && !self.method.takes_caps()
        {
            let field = if self.max_scale.is_some() {
                "max_scale"
            } else {
                "max_window_magnitude"
            };
            return Err(ShapingError::Field(FieldError::Rule {
                field: field.into(),
                message: format!(
                    "expected no {field} for this method: hard caps need method \
                     constrained_l2 or l1; got {field} set"
                ),
            }));
        }
        SAMPLE_RATE.check("sample_rate", self.sample_rate)?;
        DAMPING.check("damping", self.damping)?;
        EI_TOLERANCE.check("ei_tolerance", self.ei_tolerance)?;
        match (&self.coefficients, self.method) {
            (Some(c), Method::Given) => COEFFICIENTS.check_count("coefficients", c.len())?,
            (None, Method::Given) => {
                return Err(ShapingError::Field(FieldError::Rule {
                    field: "coefficients".into(),
                    message: "expected coefficients with method given: the B* of the basis \
                              (harmonics of them, or segments × harmonics for the versine); \
                              got none"
                        .into(),
                }));
            }
            (Some(_), _) => {
                return Err(ShapingError::Field(FieldError::Rule {
                    field: "coefficients".into(),
                    message: "expected no coefficients for this method: they are for method \
                              given; got coefficients set"
                        .into(),
                }));
            }
            (None, _) => {}
        }
        Ok(())
    }

    /// The mode list of segment `s` (the shared list for every segment if only one is given).
    pub fn segment_modes(&self, s: usize) -> &[f64] {
        match &self.modes {
            Modes::Shared(m) => m,
            Modes::PerSegment(lists) => &lists[s],
            // Refused by validation: a solved request always lists its modes.
            Modes::FromRobot(_) => &[],
        }
    }

    /// Every mode of the request, all segments together, deduplicated in order.
    pub fn all_modes(&self) -> Vec<f64> {
        let mut out: Vec<f64> = Vec::new();
        let lists: Vec<&[f64]> = match &self.modes {
            Modes::Shared(m) => vec![m],
            Modes::PerSegment(l) => l.iter().map(|v| v.as_slice()).collect(),
            Modes::FromRobot(_) => Vec::new(),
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

/// A request ready to solve: every field checked, and its modes listed (modes `"robot"` are
/// filled by `robot::resolve_segment_modes` first).
impl Validate for DesignRequest {
    type Error = ShapingError;
    fn validate(&self) -> Result<(), ShapingError> {
        DesignRequest::validate(self)?;
        if let Modes::FromRobot(_) = self.modes {
            return Err(ShapingError::Field(FieldError::Rule {
                field: "modes".into(),
                message: "expected listed modes here: modes \"robot\" are filled from the \
                          robot's configuration along the move by the routes that take a \
                          design and a robot (docs/method.md §4.4), and this one cannot; got \
                          \"robot\""
                    .into(),
            }));
        }
        Ok(())
    }
}
