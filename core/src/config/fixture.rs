//! The small run config the workspace's unit tests start from: three agents in a triangle
//! around a static target, Controller 1. One copy, so that a key renamed in the config is
//! renamed for every test at once.

/// The config text of a three-agent `fixed` run named `name` with `steps` steps of 0.01 s.
/// It ends with its `[clock]` table, so a test appends `[[faults]]` or other tables to it.
pub fn three_agents(name: &str, steps: u64) -> String {
    format!(
        r#"name = "{name}"
[swarm]
law = "fixed"
gain = 1.0
pattern = [[0.0, 0.0], [1.0, 0.0], [0.5, 1.0]]
initial = [[0.1, 0.2], [1.3, -0.1], [0.4, 1.5]]
[target]
motion = "static"
start = [0.5, 0.3]
[clock]
steps = {steps}
"#
    )
}

#[cfg(test)]
mod tests {
    use crate::config::Config;

    #[test]
    fn the_fixture_is_a_valid_config() {
        let c = Config::from_toml_str(&super::three_agents("t", 40)).unwrap();
        assert_eq!((c.n_agents(), c.clock.steps, c.name.as_str()), (3, 40, "t"));
    }
}
