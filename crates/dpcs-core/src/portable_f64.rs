//! Serde for `f64` fields that may hold NaN or ±∞ (a "not yet" marker, an unbounded window
//! end), so that checkpoints survive JSON, which has no such numbers: finite values are written
//! as numbers, the others as the strings `"NaN"`, `"inf"` and `"-inf"`. Use it with
//! `#[serde(with = "dpcs_core::portable_f64")]`; [`pair`] does the same for `(f64, f64)`.
//!
//! ```
//! #[derive(serde::Serialize, serde::Deserialize)]
//! struct T(#[serde(with = "dpcs_core::portable_f64")] f64);
//! let text = serde_json::to_string(&T(f64::NEG_INFINITY)).unwrap();
//! assert_eq!(text, "\"-inf\"");
//! assert_eq!(serde_json::from_str::<T>(&text).unwrap().0, f64::NEG_INFINITY);
//! assert!(serde_json::from_str::<T>("\"NaN\"").unwrap().0.is_nan());
//! assert_eq!(serde_json::from_str::<T>("0.1").unwrap().0, 0.1);
//! ```

use serde::{Deserialize, Deserializer, Serialize, Serializer};

#[derive(Serialize)]
#[serde(untagged)]
enum Repr<'a> {
    Number(f64),
    Word(&'a str),
}

/// Writes a finite `x` as a number, NaN and ±∞ as `"NaN"`, `"inf"`, `"-inf"`.
pub fn serialize<S: Serializer>(x: &f64, s: S) -> Result<S::Ok, S::Error> {
    let repr = if x.is_finite() {
        Repr::Number(*x)
    } else if x.is_nan() {
        Repr::Word("NaN")
    } else if *x > 0.0 {
        Repr::Word("inf")
    } else {
        Repr::Word("-inf")
    };
    repr.serialize(s)
}

/// Reads what [`serialize`] writes; any other string is an error naming the three words.
pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    #[derive(Deserialize)]
    #[serde(untagged)]
    enum Owned {
        Number(f64),
        Word(String),
    }
    match Owned::deserialize(d)? {
        Owned::Number(x) => Ok(x),
        Owned::Word(w) => match w.as_str() {
            "NaN" => Ok(f64::NAN),
            "inf" => Ok(f64::INFINITY),
            "-inf" => Ok(f64::NEG_INFINITY),
            other => Err(serde::de::Error::custom(format!(
                "expected a number, \"NaN\", \"inf\" or \"-inf\", got \"{other}\""
            ))),
        },
    }
}

/// The same for a pair `(f64, f64)`.
pub mod pair {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    #[derive(Serialize, Deserialize)]
    struct Pair(#[serde(with = "super")] f64, #[serde(with = "super")] f64);

    /// Writes `(a, b)` as a two-element list of [`super::serialize`] values.
    pub fn serialize<S: Serializer>(x: &(f64, f64), s: S) -> Result<S::Ok, S::Error> {
        Pair(x.0, x.1).serialize(s)
    }

    /// Reads what [`serialize`] writes.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<(f64, f64), D::Error> {
        let Pair(a, b) = Pair::deserialize(d)?;
        Ok((a, b))
    }
}
