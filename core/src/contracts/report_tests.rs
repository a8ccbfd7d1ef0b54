use super::*;
use serde_json::Value;

/// `report.json` of a 30-tick run with a declared freeze, as the monitor writes it.
const WRITTEN: &str = include_str!("testdata/report.json");

/// The same run's `report.json` as the monitor wrote it on 2026-12-20, before the claims,
/// the readings and the encircle tolerances were recorded.
const WRITTEN_2026_12_20: &str = include_str!("testdata/report-2026-12-20.json");

/// An older report reads: what it did not record is empty, none, or NaN.
#[test]
fn an_older_report_reads_with_defaults() {
    let old: Report = serde_json::from_str(WRITTEN_2026_12_20).unwrap();
    let new: Report = serde_json::from_str(WRITTEN).unwrap();
    assert!(old.claims.is_empty() && old.not_checked.is_none());
    assert!(old.invariants.iter().all(|i| i.reading.is_none()));
    let t = old.summary.tolerances.unwrap();
    assert!(t.radius_rel.is_nan() && t.gap_rad.is_nan() && t.angular_speed_rel.is_nan());
    // The run is the same: the same invariants and numbers.
    let names = |r: &Report| {
        r.invariants
            .iter()
            .map(|i| i.name.clone())
            .collect::<Vec<_>>()
    };
    assert_eq!(names(&old), names(&new));
    assert_eq!(old.summary.s_o_final, new.summary.s_o_final);
    assert_eq!(new.headline(), "PASS");
    let mut outside = new.clone();
    outside.law_preconditions[0].holds = false;
    assert_eq!(
        outside.headline(),
        "PASS, outside the theory of law `fixed` (equal-gains fails)"
    );
    outside.not_checked = Some(NotChecked {
        invariants: vec!["scale".into(), "angle".into()],
        after_tick: 300,
        after_secs: 3.0,
        because: "crash of agent 2".into(),
    });
    assert_eq!(
        outside.headline(),
        "PASS, outside the theory of law `fixed` (equal-gains fails), with scale, angle not checked after 3.00 s: crash of agent 2"
    );
    assert!(new
        .claims
        .iter()
        .any(|c| c.name == "lemma-5.1" && c.applies));
    let scale = new.invariants.iter().find(|i| i.name == "scale").unwrap();
    assert_eq!(scale.reading, Some(Reading::Error));
}

/// Every key the monitor writes is read, and written back with its value.
#[test]
fn a_written_report_reads_back_and_writes_the_same_json() {
    let before: Value = serde_json::from_str(WRITTEN).unwrap();
    let report: Report = serde_json::from_str(WRITTEN).unwrap();
    assert_eq!(serde_json::to_value(&report).unwrap(), before);
    assert_eq!(report.verdict, Verdict::Pass);
    assert_eq!(
        (report.law.as_str(), report.mode),
        ("fixed", ClockMode::Lockstep)
    );
    assert_eq!(report.faults[0].kind, "freeze");
    assert!(report.invariants.iter().all(|i| i.margin_series.is_some()
        || ["formation", "commands", "ticks"].contains(&i.name.as_str())));
}

/// JSON has no NaN or infinity: they are written as `null` and read back as NaN, and
/// what is read writes the same JSON again.
#[test]
fn non_finite_numbers_round_trip_as_null() {
    let mut report: Report = serde_json::from_str(WRITTEN).unwrap();
    report.invariants[0].measured = f64::NAN;
    report.invariants[0].min_margin = f64::INFINITY;
    report.summary.s_o_initial = Some(f64::NAN);
    if let Some(s) = report.invariants[0].margin_series.as_mut() {
        s.points[0].1 = f64::NEG_INFINITY;
    }
    let written = serde_json::to_value(&report).unwrap();
    assert_eq!(written["invariants"][0]["measured"], Value::Null);
    assert_eq!(
        written["invariants"][0]["margin_series"]["points"][0][1],
        Value::Null
    );
    let back: Report = serde_json::from_value(written.clone()).unwrap();
    assert!(back.invariants[0].measured.is_nan() && back.invariants[0].min_margin.is_nan());
    assert_eq!(back.summary.s_o_initial, None);
    assert_eq!(serde_json::to_value(&back).unwrap(), written);
}

/// A replay's report has no `monitor`; readers ignore keys they do not know.
#[test]
fn optional_and_unknown_keys() {
    let mut v: Value = serde_json::from_str(WRITTEN).unwrap();
    v.as_object_mut().unwrap().remove("monitor");
    v["from_a_newer_monitor"] = Value::Bool(true);
    let report: Report = serde_json::from_value(v).unwrap();
    assert!(report.monitor.is_none());
    assert!(serde_json::to_value(&report)
        .unwrap()
        .get("monitor")
        .is_none());
}
