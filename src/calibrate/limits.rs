//! The limits of a calibration request ([`CALIBRATE`]): one descriptor per field, read by
//! the request's checks, the OpenAPI document and `GET /api/defaults` (`calibrate_limits`).
//! A posted `psd` takes the identification layer's bin limits
//! ([`crate::identify::limits::BINS`] and its siblings); a `record` takes
//! [`crate::identify::limits::IDENTIFY`].

use crate::limits::{FieldLimit, items, number};

const OPEN: bool = true;
const CLOSED: bool = false;

/// Largest number of classic shapers asked for: the six there are.
pub const SHAPERS_MAX: usize = 6;
/// Most test damping ratios.
pub const TEST_DAMPING_RATIOS_MAX: usize = 8;

pub const SHAPERS: FieldLimit = items(
    "shapers",
    1,
    SHAPERS_MAX,
    None,
    "classic shapers fitted, compared in the order given (zv, mzv, zvd, ei, 2hump_ei, \
     3hump_ei); default zv, mzv, ei, 2hump_ei, 3hump_ei",
);
pub const DAMPING_RATIO: FieldLimit = number(
    "damping_ratio",
    "",
    (0.0, CLOSED),
    0.2,
    Some(0.1),
    "the damping ratio ζ_s the shapers are built for; the EI and multi-hump EI tables are \
     fits over 0–0.2",
);
pub const SCV: FieldLimit = number(
    "scv",
    "mm/s",
    (0.0, CLOSED),
    100.0,
    Some(5.0),
    "square corner velocity of the smoothing (s90) and max_accel figures; printers run \
     1–20 mm/s",
);
pub const MAX_SMOOTHING: FieldLimit = number(
    "max_smoothing",
    "mm",
    (0.0, OPEN),
    10.0,
    None,
    "only shaper frequencies whose smoothing (at 5000 mm/s²) is at most this are \
     candidates; no cap by default",
);
pub const MAX_FREQUENCY_HZ: FieldLimit = number(
    "max_frequency_hz",
    "Hz",
    (10.0, CLOSED),
    10_000.0,
    Some(200.0),
    "only PSD bins at or below this frequency count; at least the 10 Hz below which the \
     spectrum is tapered",
);
pub const TEST_DAMPING_RATIOS: FieldLimit = items(
    "test_damping_ratios",
    1,
    TEST_DAMPING_RATIOS_MAX,
    None,
    "damping ratios of the machine the remaining vibrations are the worst over; default \
     0.075, 0.1, 0.15",
);
pub const TEST_DAMPING_RATIO: FieldLimit = number(
    "test_damping_ratios[]",
    "",
    (0.0, CLOSED),
    0.9,
    None,
    "a test damping ratio ζ (below 1: an underdamped mode rings)",
);

pub const MOVE_DISTANCE: FieldLimit = number(
    "move.distance",
    "mm",
    (0.1, CLOSED),
    10_000.0,
    None,
    "the move every command is scored on (docs/calibrate.md, Moves); a printer's moves are \
     0.1 mm to a few hundred",
);
pub const MOVE_MAX_ACCEL: FieldLimit = number(
    "move.max_accel",
    "mm/s²",
    (1.0, CLOSED),
    100_000.0,
    None,
    "the printer's acceleration, every command's peak; printers run 500–30 000 mm/s²",
);
pub const MOVE_RHO: FieldLimit = FieldLimit {
    field: "move.rho",
    ..crate::shaping::limits::RHO
};
pub const MOVE_METHODS: FieldLimit = items(
    "move.methods",
    1,
    3,
    None,
    "cmdshape's fitted methods scored on the move (closed_form, constrained_l2, l1); \
     default all three",
);
pub const MOVE_MODES: FieldLimit = items(
    "move.modes_hz",
    1,
    8,
    None,
    "the modes the fitted designs remove; default the spectrum's peaks of good quality",
);
pub const MOVE_MODE: FieldLimit = number(
    "move.modes_hz[]",
    "Hz",
    (0.0, OPEN),
    10_000.0,
    None,
    "a mode within the scored spectrum (at most its top frequency)",
);

/// A posted `psd`'s limits, the score's ([`crate::identify::limits::BINS`] and its
/// siblings): both read it with the same checks.
pub const POSTED_PSD: [FieldLimit; 3] = [
    crate::identify::limits::BINS,
    crate::identify::limits::BIN_FREQUENCY_HZ,
    crate::identify::limits::BIN_POWER,
];

/// Every limit of a calibration request's own fields.
pub const CALIBRATE: [FieldLimit; 13] = [
    SHAPERS,
    DAMPING_RATIO,
    SCV,
    MAX_SMOOTHING,
    MAX_FREQUENCY_HZ,
    TEST_DAMPING_RATIOS,
    TEST_DAMPING_RATIO,
    MOVE_DISTANCE,
    MOVE_MAX_ACCEL,
    MOVE_RHO,
    MOVE_METHODS,
    MOVE_MODES,
    MOVE_MODE,
];
