//! Serde for float fields that may hold NaN or ±∞ (a diverging run's losses, an observer that
//! saw an overflow): JSON has no such numbers and `serde_json` writes them as `null`, which then
//! fails to load. Finite values stay JSON numbers (same text as before); non-finite ones are the
//! strings `"NaN"`, `"inf"` and `"-inf"`. `null` reads back as NaN, so checkpoints written
//! before this rule still load.
//!
//! Use with `#[serde(with = "crate::store::lossless_float")]` on `f32`/`f64` fields and
//! `#[serde(with = "crate::store::lossless_float::option")]` on `Option<f64>` ones.

use std::fmt;

use serde::de::{self, Deserializer, Visitor};
use serde::Serializer;

/// A float type this module handles.
pub trait Float: Copy {
    /// The value widened to f64 (exact).
    fn to_f64(self) -> f64;
    /// The value from a parsed f64 (for f32, the nearest f32, as serde_json's own f32 reader).
    fn from_f64(v: f64) -> Self;
    /// Writes a finite value as a JSON number in this type's shortest form.
    fn serialize_number<S: Serializer>(self, s: S) -> Result<S::Ok, S::Error>;
}

impl Float for f64 {
    fn to_f64(self) -> f64 {
        self
    }
    fn from_f64(v: f64) -> Self {
        v
    }
    fn serialize_number<S: Serializer>(self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_f64(self)
    }
}

impl Float for f32 {
    fn to_f64(self) -> f64 {
        f64::from(self)
    }
    fn from_f64(v: f64) -> Self {
        v as f32
    }
    fn serialize_number<S: Serializer>(self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_f32(self)
    }
}

/// The text of a non-finite value.
fn name(v: f64) -> &'static str {
    if v.is_nan() {
        "NaN"
    } else if v > 0.0 {
        "inf"
    } else {
        "-inf"
    }
}

/// Serializes `v` (see the module docs).
pub fn serialize<T: Float, S: Serializer>(v: &T, s: S) -> Result<S::Ok, S::Error> {
    let x = v.to_f64();
    if x.is_finite() { v.serialize_number(s) } else { s.serialize_str(name(x)) }
}

/// Deserializes a number, `"NaN"`/`"inf"`/`"-inf"`, or a legacy `null` (as NaN).
pub fn deserialize<'de, T: Float, D: Deserializer<'de>>(d: D) -> Result<T, D::Error> {
    d.deserialize_any(FloatVisitor { null_is_none: false })
        .map(|v| T::from_f64(v.unwrap_or(f64::NAN)))
}

/// The same rule for `Option<f64>` fields: `None` is `null`.
pub mod option {
    use super::*;

    /// Serializes `None` as `null`, `Some(v)` as [`super::serialize`] does.
    pub fn serialize<S: Serializer>(v: &Option<f64>, s: S) -> Result<S::Ok, S::Error> {
        match v {
            Some(x) => super::serialize(x, s),
            None => s.serialize_none(),
        }
    }

    /// Deserializes `null` as `None`, anything else as [`super::deserialize`] does.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<f64>, D::Error> {
        d.deserialize_any(FloatVisitor { null_is_none: true })
    }
}

struct FloatVisitor {
    /// `null` → `None` (an optional field) rather than NaN (a legacy non-finite value).
    null_is_none: bool,
}

impl<'de> Visitor<'de> for FloatVisitor {
    type Value = Option<f64>;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a number or one of \"NaN\", \"inf\", \"-inf\"")
    }

    fn visit_f64<E: de::Error>(self, v: f64) -> Result<Self::Value, E> {
        Ok(Some(v))
    }

    fn visit_i64<E: de::Error>(self, v: i64) -> Result<Self::Value, E> {
        Ok(Some(v as f64))
    }

    fn visit_u64<E: de::Error>(self, v: u64) -> Result<Self::Value, E> {
        Ok(Some(v as f64))
    }

    fn visit_str<E: de::Error>(self, v: &str) -> Result<Self::Value, E> {
        match v {
            "NaN" => Ok(Some(f64::NAN)),
            "inf" => Ok(Some(f64::INFINITY)),
            "-inf" => Ok(Some(f64::NEG_INFINITY)),
            other => Err(E::invalid_value(de::Unexpected::Str(other), &self)),
        }
    }

    fn visit_unit<E: de::Error>(self) -> Result<Self::Value, E> {
        Ok(if self.null_is_none { None } else { Some(f64::NAN) })
    }

    fn visit_none<E: de::Error>(self) -> Result<Self::Value, E> {
        self.visit_unit()
    }

    fn visit_some<D: Deserializer<'de>>(self, d: D) -> Result<Self::Value, D::Error> {
        d.deserialize_any(self)
    }
}

#[cfg(test)]
mod tests {
    use serde::{Deserialize, Serialize};

    #[derive(Debug, Serialize, Deserialize)]
    struct Row {
        #[serde(with = "super")]
        a: f64,
        #[serde(with = "super")]
        b: f32,
        #[serde(with = "super::option")]
        c: Option<f64>,
    }

    fn round_trip(a: f64, b: f32, c: Option<f64>) -> Row {
        let json = serde_json::to_string(&Row { a, b, c }).unwrap();
        serde_json::from_str(&json).unwrap_or_else(|e| panic!("{json}: {e}"))
    }

    #[test]
    fn non_finite_values_round_trip_bit_exactly() {
        for v in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 0.0, -0.0, 1e-300, f64::MAX, 0.1] {
            let r = round_trip(v, v as f32, Some(v));
            assert_eq!(r.a.to_bits(), v.to_bits(), "{v}");
            assert_eq!(r.b.to_bits(), (v as f32).to_bits(), "{v}");
            assert_eq!(r.c.map(f64::to_bits), Some(v.to_bits()), "{v}");
        }
        assert!(round_trip(1.0, 1.0, None).c.is_none());
    }

    /// Finite values keep serde_json's own text, so files written before this rule read the same.
    #[test]
    fn finite_values_keep_the_plain_json_text() {
        let json = serde_json::to_string(&Row { a: 0.1, b: 0.1, c: Some(2.5) }).unwrap();
        assert_eq!(json, r#"{"a":0.1,"b":0.1,"c":2.5}"#);
        let json = serde_json::to_string(&Row { a: f64::NAN, b: f32::NEG_INFINITY, c: Some(f64::INFINITY) }).unwrap();
        assert_eq!(json, r#"{"a":"NaN","b":"-inf","c":"inf"}"#);
    }

    /// serde_json wrote non-finite values as `null` before: they load as NaN (an optional
    /// `null` stays `None`); integers load as floats; other strings are errors.
    #[test]
    fn legacy_null_and_bad_strings() {
        let r: Row = serde_json::from_str(r#"{"a":null,"b":null,"c":null}"#).unwrap();
        assert!(r.a.is_nan() && r.b.is_nan() && r.c.is_none());
        let r: Row = serde_json::from_str(r#"{"a":3,"b":-2,"c":7}"#).unwrap();
        assert_eq!((r.a, r.b, r.c), (3.0, -2.0, Some(7.0)));
        let e = serde_json::from_str::<Row>(r#"{"a":"nope","b":1,"c":null}"#).unwrap_err();
        assert!(e.to_string().contains("nope"), "{e}");
    }
}
