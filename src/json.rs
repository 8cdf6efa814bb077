//! The JSON text of the library's requests and results, through entry points that are not
//! generic: [`FromJson`] reads a request, [`ToJson`] writes a result (refusing a non-finite
//! number, as [`crate::table::to_json`] does). Each is implemented here, for the concrete
//! types the CLI reads and writes, so serde's code for a type is compiled once, in the
//! library: a generic helper (`parse_json::<T>`, `to_json::<T>`) called from the binary
//! would compile it a second time there (it was over half of the binary's LLVM IR, README.md
//! "Fresh start").

use std::io;

use serde::Serialize;
use serde::de::DeserializeOwned;

use crate::robot::DesignAnswer;
use crate::table::{TableError, check_json};

/// A serde error with the path of the field at fault (`design.harmonics`).
pub type PathError = serde_path_to_error::Error<serde_json::Error>;

/// A request read from JSON text: the whole text one value, no trailing characters.
pub trait FromJson: Sized {
    /// The value of `text`, or the first error with the path where it arose.
    fn from_json(text: &str) -> Result<Self, PathError>;
}

/// A result written as JSON, refused (naming where) if it holds a NaN or an infinity.
pub trait ToJson {
    /// Compact JSON, checked and written as the server writes a response body
    /// (`server::download::respond`), so the two share one compiled serialiser per type.
    fn to_json(&self) -> Result<Vec<u8>, TableError>;
}

/// The one reader of request bodies and texts (the server's `server::extract::parse_json`
/// calls it too): a slice deserializer under `serde_path_to_error`, the whole input one
/// value. An error after the value (trailing characters) has the empty path.
pub(crate) fn read<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, PathError> {
    let mut de = serde_json::Deserializer::from_slice(bytes);
    let value = serde_path_to_error::deserialize(&mut de)?;
    de.end().map_err(|e| {
        serde_path_to_error::Error::new(serde_path_to_error::Track::new().path(), e)
    })?;
    Ok(value)
}

fn write<T: Serialize>(value: &T) -> Result<Vec<u8>, TableError> {
    check_json(value)?;
    let mut out = Vec::new();
    let w: &mut dyn io::Write = &mut out;
    serde_json::to_writer(w, value).map_err(|e| TableError::Io(io::Error::other(e)))?;
    Ok(out)
}

/// `cmdshape design`'s indented JSON of a design's answer, the same check first.
pub fn design_answer_pretty(answer: &DesignAnswer) -> Result<Vec<u8>, TableError> {
    check_json(answer)?;
    serde_json::to_vec_pretty(answer).map_err(|e| TableError::Io(io::Error::other(e)))
}

/// [`read`], then the belt ratio shared as the text states it: for requests whose design(s)
/// and robot are one machine ([`crate::robot::OneMachine`]).
fn read_machine<T: DeserializeOwned + crate::robot::OneMachine>(
    bytes: &[u8],
) -> Result<T, PathError> {
    let mut req: T = read(bytes)?;
    req.share_belt_ratio(&crate::robot::StatedRatios::read(bytes));
    Ok(req)
}

macro_rules! from_json {
    ($read:ident: $($t:ty),+ $(,)?) => {$(
        impl FromJson for $t {
            fn from_json(text: &str) -> Result<Self, PathError> {
                $read(text.as_bytes())
            }
        }
    )+};
}

macro_rules! to_json {
    ($($t:ty),+ $(,)?) => {$(
        impl ToJson for $t {
            fn to_json(&self) -> Result<Vec<u8>, TableError> {
                write(self)
            }
        }
    )+};
}

from_json!(
    read: serde_json::Value,
    crate::shaping::DesignRequest,
    crate::shaping::MotorTrajectory,
    crate::calibrate::CalibrateRequest,
    crate::identify::IdentifyRequest,
);
from_json!(
    read_machine: crate::optimize::OptimizeRequest,
    crate::robustness::RobustnessRequest,
);

to_json!(
    DesignAnswer,
    crate::robot::SimulationResult,
    crate::robot::Metrics,
    crate::modal::ModalSimulationResult,
    crate::modal::ModalMetrics,
    crate::optimize::OptimizeResult,
    crate::robustness::RobustnessResult,
    crate::calibrate::CalibrateResult,
    crate::identify::IdentifyResult,
    &[crate::robot::LinkModes],
);
