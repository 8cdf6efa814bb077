//! `cmdshape design`: one design, printed as JSON or as CSV samples.

use std::io::Read;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::ValueEnum;
use cmdshape::json::{FromJson, design_answer_pretty};
use cmdshape::robot;
use cmdshape::shaping::{
    Basis, DesignRequest, Method, Modes, ModesSource, QpSolver, defaults, limits,
};

#[derive(Clone, Copy, ValueEnum)]
pub enum Format {
    Json,
    Csv,
}

/// A basis or method named as in the API (`ramped_sinusoid`, `l1`, …), read through serde
/// so the CLI accepts exactly the API's names.
fn api_name<T: serde::de::DeserializeOwned>(s: &str) -> Result<T, String> {
    serde_json::from_value(serde_json::Value::String(s.to_owned())).map_err(|e| e.to_string())
}

/// The design parameters as flags; defaults are the thesis' benchmark (RS, L = 20, T = 2 s,
/// modes 3.79 and 15.3 rad/s, 1.2 rad per joint).
#[derive(clap::Args, Clone)]
pub struct DesignFlags {
    /// Basis of the shaped command: ramped_sinusoid or versine.
    #[arg(long, value_parser = api_name::<Basis>, default_value = "ramped_sinusoid")]
    pub basis: Basis,
    /// Design method (closed_form, constrained_l2, l1), comparator (bang_bang,
    /// polynomial, zv, zvd, ei), or given (explicit --coefficients).
    #[arg(long, value_parser = api_name::<Method>, default_value = "l1")]
    pub method: Method,
    #[arg(long, help = limits::HARMONICS.help("Harmonics L"), default_value_t = defaults::harmonics())]
    pub harmonics: usize,
    #[arg(long, help = limits::RHO.help("Weighting factor ρ of the frequency penalty"), default_value_t = defaults::rho(), allow_negative_numbers = true)]
    pub rho: f64,
    #[arg(long, help = limits::MOVE_TIME.help("Move time T"), default_value_t = defaults::move_time(), allow_negative_numbers = true)]
    pub move_time: f64,
    #[arg(long, help = limits::MODE.help(&format!("Mode frequencies to suppress (comma-separated, {} of them), each", limits::MODES.range())), value_delimiter = ',', default_values_t = [3.79, 15.3], allow_negative_numbers = true)]
    pub modes: Vec<f64>,
    /// Fill the modes from the default robot at each segment's configuration along the move
    /// instead of --modes (`"modes": "robot"`, docs/method.md §4.4).
    #[arg(long, conflicts_with = "modes")]
    pub modes_from_robot: bool,
    #[arg(long, help = limits::WINDOW.help("Window half-width as a fraction of each mode"), default_value_t = defaults::window(), allow_negative_numbers = true)]
    pub window: f64,
    #[arg(long, help = limits::WINDOW_POINTS.help("Penalised frequencies per window"), default_value_t = defaults::window_points())]
    pub window_points: usize,
    #[arg(long, help = limits::GRID_POINTS.help("Grid points N (per versine segment)"), default_value_t = defaults::grid_points())]
    pub grid_points: usize,
    #[arg(long, help = limits::SEGMENTS.help("Versine segments"), default_value_t = defaults::segments())]
    pub segments: usize,
    #[arg(long, help = limits::DISPLACEMENT.help(&format!("Link displacement per joint (comma-separated, {} joints), each", limits::JOINTS.range())), value_delimiter = ',', default_values_t = [1.2, 1.2], allow_negative_numbers = true)]
    pub displacement: Vec<f64>,
    #[arg(long, help = limits::GEAR_RATIO.help("Belt ratio motor : link"), default_value_t = defaults::gear_ratio(), allow_negative_numbers = true)]
    pub gear_ratio: f64,
    #[arg(long, help = limits::MAX_SCALE.help("Cap on G, the peak acceleration over the bang-bang's"), allow_negative_numbers = true)]
    pub max_scale: Option<f64>,
    #[arg(long, help = limits::MAX_WINDOW_MAGNITUDE.help("Cap on |F*| at every penalised frequency"), allow_negative_numbers = true)]
    pub max_window_magnitude: Option<f64>,
    #[arg(long, help = limits::SAMPLE_RATE.help("Sample rate of the profile and trajectories"), default_value_t = defaults::sample_rate(), allow_negative_numbers = true)]
    pub sample_rate: f64,
    #[arg(long, help = limits::DAMPING.help("Damping ratio the input shapers are designed for"), default_value_t = 0.0, allow_negative_numbers = true)]
    pub damping: f64,
    #[arg(long, help = limits::EI_TOLERANCE.help("Vibration tolerance V of the EI shaper"), default_value_t = defaults::ei_tolerance(), allow_negative_numbers = true)]
    pub ei_tolerance: f64,
    #[arg(long, help = limits::COEFFICIENT.help(&format!("With --method given: the coefficients B* (comma-separated, {} of them), each", limits::COEFFICIENTS.range())), value_delimiter = ',', allow_negative_numbers = true)]
    pub coefficients: Option<Vec<f64>>,
}

#[derive(clap::Args)]
pub struct Args {
    /// JSON design request file (`-` for standard input); replaces the design flags.
    #[arg(long, value_name = "FILE")]
    pub request: Option<PathBuf>,
    #[command(flatten)]
    pub design: DesignFlags,
    /// Output: the whole result as JSON, or one CSV row per sample (t, f*, and each motor's
    /// acceleration, velocity and position).
    #[arg(long, value_enum, default_value = "json")]
    pub format: Format,
}

/// A file's text, or standard input's for `-`.
pub fn read_input(path: &std::path::Path) -> Result<String, String> {
    let mut text = String::new();
    if path.as_os_str() == "-" {
        std::io::stdin()
            .read_to_string(&mut text)
            .map_err(|e| format!("reading standard input: {e}"))?;
    } else {
        text = std::fs::read_to_string(path)
            .map_err(|e| format!("reading {}: {e}", path.display()))?;
    }
    Ok(text)
}

impl DesignFlags {
    /// The design request the flags describe.
    pub fn request(&self) -> DesignRequest {
        DesignRequest {
            basis: self.basis,
            method: self.method,
            harmonics: self.harmonics,
            rho: self.rho,
            move_time: self.move_time,
            modes: if self.modes_from_robot {
                Modes::FromRobot(ModesSource::Robot)
            } else {
                Modes::Shared(self.modes.clone())
            },
            window: self.window,
            window_points: self.window_points,
            grid_points: self.grid_points,
            segments: self.segments,
            displacement: self.displacement.clone(),
            gear_ratio: self.gear_ratio,
            max_scale: self.max_scale,
            max_window_magnitude: self.max_window_magnitude,
            sample_rate: self.sample_rate,
            damping: self.damping,
            ei_tolerance: self.ei_tolerance,
            solver: QpSolver::ActiveSet,
            cutting_planes: true,
            coefficients: self.coefficients.clone(),
        }
    }
}

/// A request of type `T` from JSON text (read by the library, [`FromJson`]); an error names
/// `what` and the field at fault as the server's envelope names it (`design request:
/// harmonics: invalid type: …`).
pub fn parse_json<T: FromJson>(what: &str, text: &str) -> Result<T, String> {
    T::from_json(text).map_err(|e| match e.path().to_string() {
        p if p == "." => format!("{what}: {}", e.inner()),
        p => format!("{what}: {p}: {}", e.inner()),
    })
}

/// A design request from JSON (see [`parse_json`]).
fn parse_request(text: &str) -> Result<DesignRequest, String> {
    parse_json("design request", text)
}

pub fn run(args: Args) -> ExitCode {
    let request = match &args.request {
        Some(path) => read_input(path).and_then(|text| parse_request(&text)),
        None => Ok(args.design.request()),
    };
    let result = request.and_then(|req| robot::design_answer(&req).map_err(|e| e.to_string()));
    match result {
        Ok(result) => {
            let text = match args.format {
                Format::Json => match design_answer_pretty(&result).map(String::from_utf8) {
                    Ok(Ok(text)) => text + "\n",
                    Ok(Err(e)) => {
                        eprintln!("cmdshape design: {e}");
                        return ExitCode::FAILURE;
                    }
                    Err(e) => {
                        eprintln!("cmdshape design: {e}");
                        return ExitCode::FAILURE;
                    }
                },
                Format::Csv => match super::csv_text(&result) {
                    Ok(text) => text,
                    Err(e) => {
                        eprintln!("cmdshape design: {e}");
                        return ExitCode::FAILURE;
                    }
                },
            };
            super::print(&text)
        }
        Err(e) => {
            eprintln!("cmdshape design: {e}");
            ExitCode::from(2)
        }
    }
}
