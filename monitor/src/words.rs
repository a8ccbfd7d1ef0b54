//! Numbers as the monitor writes them for people (report.md, the claims' sentences, the
//! plots' titles): three significant digits, scientific notation far from 1.

/// Three significant digits, in scientific notation below 1e-3 and from 1e5; zero as `0`.
pub fn num(x: f64) -> String {
    let a = x.abs();
    if x == 0.0 {
        "0".into()
    } else if !x.is_finite() {
        format!("{x}")
    } else if (1e-3..1e5).contains(&a) {
        let decimals = (2 - a.log10().floor() as i64).max(0) as usize;
        format!("{x:.decimals$}")
    } else {
        format!("{x:.2e}")
    }
}

/// A relative change as a percentage: `7.7 %`, `1.0e-13 %`.
pub fn percent(relative: f64) -> String {
    let p = 100.0 * relative;
    if p == 0.0 {
        "0 %".into()
    } else if p.abs() >= 0.1 {
        format!("{p:.1} %")
    } else {
        format!("{p:.1e} %")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_read_as_people_write_them() {
        assert_eq!(num(0.0), "0");
        assert_eq!(num(0.5216), "0.522");
        assert_eq!(num(0.1), "0.100");
        assert_eq!(num(1.304), "1.30");
        assert_eq!(num(132.49), "132");
        assert_eq!(num(1.013e-15), "1.01e-15");
        assert_eq!(num(-2.5e6), "-2.50e6");
        assert_eq!(percent(0.077), "7.7 %");
        assert_eq!(percent(1.0e-15), "1.0e-13 %");
    }
}
