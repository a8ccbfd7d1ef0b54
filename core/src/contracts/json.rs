//! JSON has no NaN and no infinity: serde_json writes a non-finite `f64` as `null`, and the
//! contracts read every `null` `f64` back as NaN with these.

use serde::{Deserialize, Deserializer};

/// Read an `f64` that serde_json wrote as `null` (it was NaN or infinite) as NaN.
pub fn nan_if_null<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

pub(super) fn pairs_nan_if_null<'de, D: Deserializer<'de>>(
    d: D,
) -> Result<Vec<(u64, f64)>, D::Error> {
    let v = Vec::<(u64, Option<f64>)>::deserialize(d)?;
    Ok(v.into_iter()
        .map(|(k, x)| (k, x.unwrap_or(f64::NAN)))
        .collect())
}

pub(super) fn triples_nan_if_null<'de, D: Deserializer<'de>>(
    d: D,
) -> Result<Vec<(usize, usize, f64)>, D::Error> {
    let v = Vec::<(usize, usize, Option<f64>)>::deserialize(d)?;
    Ok(v.into_iter()
        .map(|(i, j, x)| (i, j, x.unwrap_or(f64::NAN)))
        .collect())
}

/// NaN, the default of a number a report written before it was recorded does not have.
pub(super) fn nan() -> f64 {
    f64::NAN
}
