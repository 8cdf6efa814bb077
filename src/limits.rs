//! The limits of every request field, one descriptor ([`FieldLimit`]) per field, read by the
//! checks, the OpenAPI document, `GET /api/defaults` and the CLI help, so they cannot
//! disagree. Each layer keeps its own table (`shaping::limits`, `robot::limits`,
//! `identify::limits`, `modal::limits`, `study::limits`); the framework is here: the kind of
//! a field, the range check, the field error every layer's error wraps, and [`Valid`], the
//! checked request the computations take.

use serde::{Serialize, Serializer};

/// What a descriptor's bounds bound; in the JSON, `kind` (`number`, `integer` or `count`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum FieldKind {
    /// A real number.
    Number,
    /// An integer field (`harmonics`, `points`).
    Integer,
    /// The length of a list (unit `items`).
    Count,
}

impl FieldKind {
    /// True for integers and counts.
    pub const fn is_integer(self) -> bool {
        !matches!(self, FieldKind::Number)
    }

    /// A descriptor's JSON says both its `kind` and (as it always has) `integer`: true for
    /// integers and counts.
    fn serialize<S: Serializer>(kind: &FieldKind, s: S) -> Result<S::Ok, S::Error> {
        KindJson {
            kind: *kind,
            integer: kind.is_integer(),
        }
        .serialize(s)
    }
}

/// The JSON of a descriptor's [`FieldKind`], flattened into it.
#[derive(Serialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
struct KindJson {
    kind: FieldKind,
    /// True for an integer or a count.
    integer: bool,
}

/// A request whose fields were checked ([`Validate`]): only [`Valid::new`] (a borrowed
/// request) and [`Valid::owned`] make one, so a computation that takes a `Valid` cannot be
/// handed an unchecked request.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Valid<T>(T);

/// A request that checks its own fields against its limits table.
pub trait Validate {
    type Error;
    /// Every field in its range, and every rule between fields kept.
    fn validate(&self) -> Result<(), Self::Error>;
}

impl<'a, T: Validate> Valid<&'a T> {
    /// `req`, once its checks pass.
    pub fn new(req: &'a T) -> Result<Self, T::Error> {
        req.validate()?;
        Ok(Valid(req))
    }
}

impl<T: Validate> Valid<T> {
    /// `req`, once its checks pass, kept (e.g. checked when a job is submitted, run later).
    pub fn owned(req: T) -> Result<Self, T::Error> {
        req.validate()?;
        Ok(Valid(req))
    }

    /// The checked request, borrowed.
    pub fn as_ref(&self) -> Valid<&T> {
        Valid(&self.0)
    }
}

impl<T> std::ops::Deref for Valid<T> {
    type Target = T;
    fn deref(&self) -> &T {
        &self.0
    }
}

/// One field's unit, accepted range, default and the reason for its bounds. A list
/// field has two: one for its length (a [`FieldKind::Count`], unit `items`) and one for
/// each element.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct FieldLimit {
    /// The field's name in the request (and the CLI flag `--name` with `-` for `_`).
    pub field: &'static str,
    pub unit: &'static str,
    pub min: f64,
    pub max: f64,
    /// `min` itself is refused: the range is (min, max].
    pub min_exclusive: bool,
    /// What the bounds bound; in the JSON, `kind` and `integer` (true for an integer or a
    /// count).
    #[serde(flatten, serialize_with = "FieldKind::serialize")]
    #[cfg_attr(feature = "openapi", schema(inline, value_type = KindJson))]
    pub kind: FieldKind,
    /// The default, where it is one number.
    pub default: Option<f64>,
    /// Why the bounds are where they are.
    pub reason: &'static str,
}

impl FieldLimit {
    /// `(0, 600]`, `[0, 1e6]` or `1..=60`.
    pub fn range(&self) -> String {
        if self.kind.is_integer() {
            format!("{}..={}", self.min, self.max)
        } else {
            let open = if self.min_exclusive { "(" } else { "[" };
            format!("{open}{}, {}]", Number(self.min), Number(self.max))
        }
    }

    fn holds(&self, v: f64) -> bool {
        let above = if self.min_exclusive {
            v > self.min
        } else {
            v >= self.min
        };
        v.is_finite() && above && v <= self.max
    }

    /// What the field accepts, as a message says it: `a number in (0, 600] s`, `an
    /// integer in 1..=60`.
    pub fn expected(&self) -> String {
        let unit = if self.unit.is_empty() {
            String::new()
        } else {
            format!(" {}", self.unit)
        };
        let kind = if self.kind.is_integer() {
            "an integer"
        } else {
            "a number"
        };
        format!("{kind} in {}{unit}", self.range())
    }

    /// The one range check of every layer: `v` (the value of the field at `path`) must
    /// be in range. Each layer's error takes an [`OutOfRange`] (`From`), so `?` names the
    /// field in the caller's own error. A bound that depends on the request (a record's
    /// Nyquist frequency) is a copy of the descriptor with that bound:
    /// `FieldLimit { max: nyquist, ..MAX_FREQUENCY }.check(..)`.
    pub fn check(&self, path: &str, v: f64) -> Result<(), OutOfRange> {
        if self.holds(v) {
            Ok(())
        } else {
            Err(OutOfRange {
                field: path.to_string(),
                value: Number(v).to_string(),
                expected: self.expected(),
            })
        }
    }

    /// A count (of items, or an integer field) must be in range: `9 items` against
    /// `1..=8 items`, or an integer field's value against `an integer in 1..=60`.
    pub fn check_count(&self, path: &str, n: usize) -> Result<(), OutOfRange> {
        if self.holds(n as f64) {
            Ok(())
        } else if self.kind != FieldKind::Count {
            self.check(path, n as f64)
        } else {
            Err(OutOfRange {
                field: path.to_string(),
                value: format!("{n} {}", self.unit),
                expected: format!("{} {}", self.range(), self.unit),
            })
        }
    }

    /// [`FieldLimit::check`] where the value's path is the descriptor's `field`.
    pub fn check_field(&self, v: f64) -> Result<(), OutOfRange> {
        self.check(self.field, v)
    }

    /// [`FieldLimit::check_count`] where the count's path is the descriptor's `field`.
    pub fn check_count_field(&self, n: usize) -> Result<(), OutOfRange> {
        self.check_count(self.field, n)
    }

    /// The descriptor's default, for a `const` block: a field without one is a build
    /// error, not a panic.
    pub const fn required_default(&self) -> f64 {
        match self.default {
            Some(d) => d,
            None => panic!("the field has no default in the limits table"),
        }
    }

    /// The CLI help of the field's flag: `what`, then the range, unit and reason.
    pub fn help(&self, what: &str) -> String {
        let unit = if self.unit.is_empty() {
            String::new()
        } else {
            format!(" {}", self.unit)
        };
        format!("{what}, {}{unit} ({})", self.range(), self.reason)
    }
}

/// A number as an error message or a range shows it: Rust's shortest round-trip digits,
/// in exponent form outside 1e-4..1e7, so 1e9 is `1e9` and 5e-324 is not 324 digits.
#[derive(Debug, Clone, Copy)]
pub struct Number(pub f64);

impl std::fmt::Display for Number {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let a = self.0.abs();
        if a != 0.0 && a.is_finite() && !(1e-4..1e7).contains(&a) {
            write!(f, "{:e}", self.0)
        } else {
            write!(f, "{}", self.0)
        }
    }
}

/// A value outside its field's range: what [`FieldLimit::check`] returns, and what every
/// layer's error turns into its `InvalidParameter` (the message `field = value is out of
/// range: expected …`).
#[derive(Debug, Clone, PartialEq)]
pub struct OutOfRange {
    /// The field's path in the request (`peaks.threshold`, `plant.modes[1]`).
    pub field: String,
    pub value: String,
    pub expected: String,
}

/// A request field at fault, the `Field` variant of every layer's error: a value out of
/// its range, or a rule between fields broken (exactly one of design and profile; a cap
/// the method cannot take), where no value is out of a range and the message says it all.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FieldError {
    #[error("{0}")]
    OutOfRange(OutOfRange),
    #[error("{message}")]
    Rule { field: String, message: String },
}

impl FieldError {
    /// The field's path in the request.
    pub fn field(&self) -> &str {
        match self {
            FieldError::OutOfRange(e) => &e.field,
            FieldError::Rule { field, .. } => field,
        }
    }

    /// The same error with its field named under `parent` (`rho` → `design.rho`).
    pub fn within(self, parent: &str) -> Self {
        match self {
            FieldError::OutOfRange(e) => FieldError::OutOfRange(OutOfRange {
                field: format!("{parent}.{}", e.field),
                ..e
            }),
            FieldError::Rule { field, message } => FieldError::Rule {
                field: format!("{parent}.{field}"),
                message,
            },
        }
    }
}

/// For a layer's error with a `Field(FieldError)` variant: `From<OutOfRange>` (so `?` on
/// a check names the field in that error), and its constructor `invalid(field, value,
/// expected)` of a value out of range.
macro_rules! field_error_of {
    ($error:ty) => {
        impl From<$crate::limits::OutOfRange> for $error {
            fn from(e: $crate::limits::OutOfRange) -> Self {
                Self::Field($crate::limits::FieldError::OutOfRange(e))
            }
        }

        impl $error {
            pub(crate) fn invalid(
                field: impl Into<String>,
                value: impl std::fmt::Display,
                expected: impl Into<String>,
            ) -> Self {
                $crate::limits::OutOfRange {
                    field: field.into(),
                    value: value.to_string(),
                    expected: expected.into(),
                }
                .into()
            }
        }
    };
}
pub(crate) use field_error_of;

impl std::fmt::Display for OutOfRange {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} = {} is out of range: expected {}",
            self.field, self.value, self.expected
        )
    }
}

/// The message when a request must give exactly one of `choices` (name, what it is) and
/// gives `given` of them: `expected exactly one of design (a design request) or
/// profile (a sampled profile); got neither`. Not a range error: no value to show.
pub fn one_of(choices: &[(&str, &str)], given: &[&str]) -> String {
    let named: Vec<String> = choices.iter().map(|(n, w)| format!("{n} ({w})")).collect();
    let list = match named.split_last() {
        Some((last, [])) => last.clone(),
        Some((last, rest)) => format!("{} or {last}", rest.join(", ")),
        None => String::new(),
    };
    let got = match given {
        [] if choices.len() == 2 => "neither".to_string(),
        [] => "none".to_string(),
        [a, b] if choices.len() == 2 => format!("both, {a} and {b}"),
        _ => given.join(" and "),
    };
    format!("expected exactly one of {list}; got {got}")
}

/// An integer field's descriptor; every layer's table builds its own with it.
pub const fn count(
    field: &'static str,
    unit: &'static str,
    min: usize,
    max: usize,
    default: Option<f64>,
    reason: &'static str,
) -> FieldLimit {
    FieldLimit {
        field,
        unit,
        min: min as f64,
        max: max as f64,
        min_exclusive: false,
        kind: FieldKind::Integer,
        default,
        reason,
    }
}

/// A list's length descriptor (unit `items`): `9 items` is out of `1..=8 items`.
pub const fn items(
    field: &'static str,
    min: usize,
    max: usize,
    default: Option<f64>,
    reason: &'static str,
) -> FieldLimit {
    FieldLimit {
        kind: FieldKind::Count,
        ..count(field, "items", min, max, default, reason)
    }
}

/// A real-valued field's descriptor; every layer's table builds its own with it.
pub const fn number(
    field: &'static str,
    unit: &'static str,
    (min, min_exclusive): (f64, bool),
    max: f64,
    default: Option<f64>,
    reason: &'static str,
) -> FieldLimit {
    FieldLimit {
        field,
        unit,
        min,
        max,
        min_exclusive,
        kind: FieldKind::Number,
        default,
        reason,
    }
}
