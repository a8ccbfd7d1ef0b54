use super::*;
use crate::sensing::FrameSpec;

const GOOD: &str = r#"
name = "example"
[swarm]
law = "fixed"
gain = 1.0
dalpha = 0.0
pattern = [[0.0, 0.0], [1.0, 0.0], [0.5, 1.0]]
initial = [[0.1, 0.2], [1.3, -0.1], [0.4, 1.5]]
[target]
motion = "sinusoid"
start = [0.5, 0.3]
velocity = [0.0, 0.0]
amplitude = [0.5, 0.5]
omega = [0.5, 1.0]
phase = [0.0, 0.0]
[sensing]
frames = [0.3, -1.2, 2.0]
scales = [1.0, 1.0, 1.0]
noise_std = 0.0
seed = 1
[clock]
mode = "lockstep"
dt = 0.01
steps = 2000
"#;

pub(super) fn key_of(text: &str) -> String {
    match Config::from_toml_str(text) {
        Err(ConfigError::Invalid { key, .. }) => key,
        other => panic!("expected an invalid key, got {other:?}"),
    }
}

#[test]
fn run_dirs_are_named_by_utc_time() {
    let t = std::time::UNIX_EPOCH + std::time::Duration::from_secs(1_796_000_000);
    assert_eq!(
        default_run_dir("ex", t),
        std::path::Path::new("runs/ex-20261130-005320")
    );
}

#[test]
fn the_contract_example_parses() {
    let c = Config::from_toml_str(GOOD).unwrap();
    assert_eq!(c.n_agents(), 3);
    assert_eq!(c.clock.steps, 2000);
    assert_eq!(c.law.name(), "fixed");
    assert_eq!(c.sensing.frames, FrameSpec::Given(vec![0.3, -1.2, 2.0]));
}

#[test]
fn unknown_keys_are_rejected_with_their_name() {
    let err = Config::from_toml_str(&GOOD.replace("seed = 1", "seed = 1\nsead = 2")).unwrap_err();
    let msg = err.to_string();
    assert!(matches!(err, ConfigError::Parse(_)));
    assert!(msg.contains("sead"), "{msg}");
    let err =
        Config::from_toml_str(&GOOD.replace("law = \"fixed\"", "law = \"spinning\"")).unwrap_err();
    assert!(err.to_string().contains("spinning"), "{err}");
}

#[test]
fn a_missing_table_is_named_not_pointed_at() {
    let start = GOOD.find("[target]").unwrap();
    let end = GOOD[start + 1..]
        .find("\n[")
        .map_or(GOOD.len(), |e| start + 1 + e);
    let without = format!("# a comment\n{}{}", &GOOD[..start], &GOOD[end..]);
    match Config::from_toml_str(&without) {
        Err(ConfigError::Invalid { key, message }) => {
            assert_eq!(key, "target");
            assert!(message.contains("add a `[target]` table"), "{message}");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn bad_values_name_their_key() {
    assert_eq!(
        key_of(&GOOD.replace("gain = 1.0", "gain = 0.0")),
        "swarm.gain"
    );
    assert_eq!(
        key_of(&GOOD.replace("gain = 1.0", "gain = -2.0")),
        "swarm.gain"
    );
    assert_eq!(
        key_of(&GOOD.replace("law = \"fixed\"", "law = \"rotating\"")),
        "swarm.dalpha"
    );
    assert_eq!(
        key_of(
            &GOOD
                .replace("law = \"fixed\"", "law = \"rotating-sampled\"")
                .replace("dalpha = 0.0", "dalpha = 1.6")
        ),
        "swarm.dalpha"
    );
    assert_eq!(
        key_of(
            &GOOD
                .replace("[0.4, 1.5]]", "]")
                .replace("[1.3, -0.1], ", "[1.3, -0.1]")
        ),
        "swarm.initial"
    );
    assert_eq!(
        key_of(&GOOD.replace("frames = [0.3, -1.2, 2.0]", "frames = [0.3]")),
        "sensing.frames"
    );
    assert_eq!(
        key_of(&GOOD.replace("frames = [0.3, -1.2, 2.0]", "frames = \"tilted\"")),
        "sensing.frames"
    );
    assert_eq!(
        key_of(&GOOD.replace("noise_std = 0.0", "noise_std = -1.0")),
        "sensing.noise_std"
    );
    assert_eq!(
        key_of(&GOOD.replace("steps = 2000", "steps = 0")),
        "clock.steps"
    );
    assert_eq!(
        key_of(&GOOD.replace("name = \"example\"", "name = \"a b\"")),
        "name"
    );
    assert_eq!(key_of(&GOOD.replace("dt = 0.01", "dt = 2.0")), "swarm.gain");
}

#[test]
fn the_record_level_is_read_and_checked() {
    assert_eq!(
        Config::from_toml_str(GOOD).unwrap().monitor.record,
        Record::All
    );
    let c = Config::from_toml_str(&format!("{GOOD}[monitor]\nrecord = \"truth\"\n")).unwrap();
    assert_eq!(c.monitor.record, Record::Truth);
    let e = Config::from_toml_str(&format!("{GOOD}[monitor]\nrecord = \"some\"\n")).unwrap_err();
    assert!(
        e.to_string().contains("some") && e.to_string().contains("record"),
        "{e}"
    );
}

#[test]
fn wrong_initial_length_says_what_to_do() {
    let text = GOOD.replace(
        "initial = [[0.1, 0.2], [1.3, -0.1], [0.4, 1.5]]",
        "initial = [[0.1, 0.2], [1.3, -0.1]]",
    );
    let msg = Config::from_toml_str(&text).unwrap_err().to_string();
    assert!(
        msg.contains("swarm.initial") && msg.contains("has 2 entries") && msg.contains("3"),
        "{msg}"
    );
}
