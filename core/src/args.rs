//! Value parsers of the binaries' flags (clap's `value_parser = ...`): what a flag of seconds
//! or of a rate accepts is said once, here. A bad value is a usage error (exit 2) that names
//! the flag: clap puts `invalid value '-5' for '--timeout <SECS>'` before the reason.

/// Longest duration a flag takes, s (about 31 years): anything longer would overflow the
/// clock's arithmetic.
pub const MAX_SECS: f64 = 1e9;

/// A duration in seconds: finite, above zero, at most [`MAX_SECS`].
pub fn positive_secs(text: &str) -> Result<f64, String> {
    let secs = number(text)?;
    if secs > 0.0 && secs <= MAX_SECS {
        Ok(secs)
    } else {
        Err(format!(
            "give a positive, finite number of seconds (at most {MAX_SECS:e})"
        ))
    }
}

/// A rate per second: finite, zero (none) or above, at most 1e6.
pub fn rate_hz(text: &str) -> Result<f64, String> {
    let hz = number(text)?;
    if (0.0..=1e6).contains(&hz) {
        Ok(hz)
    } else {
        Err("give a rate per second from 0 (none) to 1e6".into())
    }
}

fn number(text: &str) -> Result<f64, String> {
    let v: f64 = text
        .trim()
        .parse()
        .map_err(|_| format!("`{text}` is not a number"))?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(format!("`{text}` is not a finite number"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seconds_must_be_positive_and_finite() {
        assert_eq!(positive_secs("2.5"), Ok(2.5));
        assert_eq!(positive_secs("1e9"), Ok(1e9));
        for bad in [
            "0", "-5", "-0", "nan", "inf", "-inf", "1e300", "", "5s", "0x10",
        ] {
            assert!(positive_secs(bad).is_err(), "{bad}");
        }
        assert!(positive_secs("-5").unwrap_err().contains("positive"));
    }

    #[test]
    fn rates_may_be_zero() {
        assert_eq!(rate_hz("0"), Ok(0.0));
        assert_eq!(rate_hz("20"), Ok(20.0));
        for bad in ["-1", "nan", "inf", "1e7"] {
            assert!(rate_hz(bad).is_err(), "{bad}");
        }
    }
}
