//! Integer request fields read from any integral JSON number (docs/api.md, "The API at
//! a glance").
//!
//! JSON Schema's `integer` is a number with a zero fractional part, so `20`, `20.0` and
//! `2e1` are all the integer 20, and the OpenAPI document declares the request's integer
//! fields `integer`. serde reads a `usize` from `20` only; every integer field of every
//! request therefore reads through [`deserialize`] (or [`option`] for an optional one):
//!
//! ```text
//! #[serde(default = "defaults::harmonics", deserialize_with = "crate::integral::deserialize")]
//! pub harmonics: usize,
//! ```
//!
//! A number with a fractional part (`20.5`) is refused as not an integer (serde's `invalid
//! type`), a negative one or one beyond the field's type as out of its range (`invalid
//! value`); each message names the range the type holds. The field's own limits descriptor
//! (`crate::limits`) is checked afterwards, on the integer, as for `20`.
//!
//! A number written with a fraction or an exponent is read by the JSON parser as a binary
//! floating-point number, exact for integers up to 2⁵³ = 9007199254740992 only: `1e17` may
//! stand for any of several integers, so such a number above 2⁵³ is refused (write it
//! without a fraction or an exponent: `100000000000000000` is read exactly). This bounds
//! only a `u64` seed in practice; every other integer field's limits lie far below 2⁵³.

use std::fmt;
use std::marker::PhantomData;

use serde::de::{self, Deserializer, Unexpected, Visitor};

/// The largest integer a JSON number with a fraction or an exponent gives exactly: 2⁵³.
pub const EXACT_FLOAT_MAX: u64 = 1 << 53;

/// An unsigned integer type a request field may have.
pub trait Unsigned: TryFrom<u64> + Copy {
    /// The type's largest value, for the message.
    const MAX: u64;
}

impl Unsigned for usize {
    const MAX: u64 = usize::MAX as u64;
}

impl Unsigned for u32 {
    const MAX: u64 = u32::MAX as u64;
}

impl Unsigned for u64 {
    const MAX: u64 = u64::MAX;
}

/// Read an integer field from any integral JSON number in the type's range.
pub fn deserialize<'de, D, T>(d: D) -> Result<T, D::Error>
where
    D: Deserializer<'de>,
    T: Unsigned,
{
    d.deserialize_any(IntegralVisitor(PhantomData))
}

/// [`deserialize`] for an optional field: `null` is `None`. The field needs
/// `#[serde(default)]` to be optional in the body as well.
pub fn option<'de, D, T>(d: D) -> Result<Option<T>, D::Error>
where
    D: Deserializer<'de>,
    T: Unsigned,
{
    d.deserialize_option(OptionVisitor(PhantomData))
}

struct IntegralVisitor<T>(PhantomData<T>);

impl<T: Unsigned> IntegralVisitor<T> {
    fn convert<E: de::Error>(&self, v: u64, unexpected: Unexpected) -> Result<T, E> {
        T::try_from(v).map_err(|_| E::invalid_value(unexpected, self))
    }
}

impl<'de, T: Unsigned> Visitor<'de> for IntegralVisitor<T> {
    type Value = T;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(
            f,
            "an integer in 0..={} (any integral JSON number: 20 or 20.0)",
            T::MAX
        )
    }

    fn visit_u64<E: de::Error>(self, v: u64) -> Result<T, E> {
        self.convert(v, Unexpected::Unsigned(v))
    }

    fn visit_i64<E: de::Error>(self, v: i64) -> Result<T, E> {
        match u64::try_from(v) {
            Ok(u) => self.convert(u, Unexpected::Signed(v)),
            Err(_) => Err(E::invalid_value(Unexpected::Signed(v), &self)),
        }
    }

    fn visit_f64<E: de::Error>(self, v: f64) -> Result<T, E> {
        if !v.is_finite() || v.fract() != 0.0 {
            return Err(E::invalid_type(Unexpected::Float(v), &self));
        }
        if v < 0.0 || v > T::MAX as f64 {
            return Err(E::invalid_value(Unexpected::Float(v), &self));
        }
        if v > EXACT_FLOAT_MAX as f64 {
            return Err(E::invalid_value(Unexpected::Float(v), &Inexact(T::MAX)));
        }
        // Integral and at most 2^53: the cast is exact.
        self.convert(v as u64, Unexpected::Float(v))
    }
}

/// The message of an integral float above 2⁵³.
struct Inexact(u64);

impl de::Expected for Inexact {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(
            f,
            "an integer in 0..={}, written without a fraction or an exponent above \
             2^53 = {EXACT_FLOAT_MAX} (beyond it a number with a fraction or an exponent \
             is a float that does not say which integer it is)",
            self.0
        )
    }
}

struct OptionVisitor<T>(PhantomData<T>);

impl<'de, T: Unsigned> Visitor<'de> for OptionVisitor<T> {
    type Value = Option<T>;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        IntegralVisitor::<T>(PhantomData).expecting(f)?;
        f.write_str(" or null")
    }

    fn visit_none<E: de::Error>(self) -> Result<Option<T>, E> {
        Ok(None)
    }

    fn visit_unit<E: de::Error>(self) -> Result<Option<T>, E> {
        Ok(None)
    }

    fn visit_some<D: Deserializer<'de>>(self, d: D) -> Result<Option<T>, D::Error> {
        deserialize(d).map(Some)
    }
}
