//! The JSON text of the library's requests and results, through entry points that are not
//! generic: [`FromJson`] reads a request, [`ToJson`] writes a result ([`crate::table::to_json`]'s
//! check included). Each is implemented here, for the concrete types the CLI reads and
//! writes, so serde's code for a type is compiled once, in the library: a generic helper
//! (`parse_json::<T>`, `to_json::<T>`) called from the binary would compile it a second time
//! there (it was over half of the binary's LLVM IR, README.md "Quick start").

use serde::Serialize;
use serde::de::DeserializeOwned;

use crate::table::{TableError, check_json, to_json};

/// A serde error with the path of the field at fault (`design.harmonics`).
pub type PathError = serde_path_to_error::Error<serde_json::Error>;

/// A request read from JSON text: the whole text one value, no trailing characters.
pub trait FromJson: Sized {
    /// The value of `text`, or the first error with the path where it arose.
    fn from_json(text: &str) -> Result<Self, PathError>;
}

/// A result written as JSON, refused (naming where) if it holds a NaN or an infinity.
pub trait ToJson {
    /// Compact JSON, as [`crate::table::to_json`] writes it.
    fn to_json(&self) -> Result<Vec<u8>, TableError>;
    /// Indented JSON, the same check first.
    fn to_json_pretty(&self) -> Result<Vec<u8>, TableError>;
}

fn read<T: DeserializeOwned>(text: &str) -> Result<T, PathError> {
    let mut de = serde_json::Deserializer::from_str(text);
    let value = serde_path_to_error::deserialize(&mut de)?;
    de.end().map_err(|e| {
        serde_path_to_error::Error::new(serde_path_to_error::Track::new().path(), e)
    })?;
    Ok(value)
}

fn pretty<T: Serialize + ?Sized>(value: &T) -> Result<Vec<u8>, TableError> {
    check_json(value)?;
    serde_json::to_vec_pretty(value).map_err(|e| TableError::Io(std::io::Error::other(e)))
}

macro_rules! from_json {
    ($($t:ty),+ $(,)?) => {$(
        impl FromJson for $t {
            fn from_json(text: &str) -> Result<Self, PathError> {
                read(text)
            }
        }
    )+};
}

macro_rules! to_json {
    ($($t:ty),+ $(,)?) => {$(
        impl ToJson for $t {
            fn to_json(&self) -> Result<Vec<u8>, TableError> {
                to_json(self)
            }
            fn to_json_pretty(&self) -> Result<Vec<u8>, TableError> {
                pretty(self)
            }
        }
    )+};
}

from_json!(
    serde_json::Value,
    crate::shaping::DesignRequest,
    crate::shaping::MotorTrajectory,
    crate::optimize::OptimizeRequest,
    crate::robustness::RobustnessRequest,
    crate::calibrate::CalibrateRequest,
    crate::identify::IdentifyRequest,
);

to_json!(
    crate::robot::DesignAnswer,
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
