//! `[network]`: where `enclose run` places the run's processes. By default every process
//! is on this machine's loopback; `hosts = "netns"` puts them on Linux network-namespace
//! hosts joined by a bridge (the router, world and monitor on one, each agent process on
//! its own), which the fault kinds on links (`link-loss`, `partition`) need.

use serde::{Deserialize, Serialize};

use super::ConfigError;
use crate::faults::Fault;

/// `[network]` of a run's config.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Network {
    /// Where the processes run.
    #[serde(default)]
    pub hosts: Hosts,
}

/// Where `enclose run` starts the run's processes.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Hosts {
    /// Every process on this machine's loopback.
    #[default]
    Loopback,
    /// One Linux network namespace per agent process and one for the router, the world and
    /// the monitor, on one bridge; needs root, iproute2 and (for `link-loss`) nftables.
    Netns,
}

impl Network {
    /// A fault on the links between hosts needs the hosts: the first such fault off them
    /// is refused, naming its index and the key to set.
    pub(super) fn check_faults(&self, faults: &[Fault]) -> Result<(), ConfigError> {
        if self.hosts == Hosts::Netns {
            return Ok(());
        }
        match faults.iter().find(|f| f.kind.on_links()) {
            None => Ok(()),
            Some(f) => Err(ConfigError::Invalid {
                key: format!("faults[{}].kind", f.index),
                message: format!(
                    "`{}` acts on the links between network-namespace hosts: set `[network] hosts = \"netns\"` (enclose run then needs root, iproute2 and nftables)",
                    f.kind.name()
                ),
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::config::fixture::three_agents;
    use crate::config::{Config, ConfigError};

    const LOSS: &str = "[[faults]]\nkind = \"link-loss\"\nstart = 1.0\nduration = 1.0\npercent = 10\nagents = [1]\n";

    #[test]
    fn a_link_fault_off_the_hosts_is_refused_by_its_index() {
        let base = three_agents("n", 500);
        let text = format!("{base}[[faults]]\nkind = \"drop\"\nstart = 0.5\n{LOSS}");
        match Config::from_toml_str(&text) {
            Err(ConfigError::Invalid { key, message }) => {
                assert_eq!(key, "faults[1].kind");
                assert!(message.contains("[network] hosts = \"netns\""), "{message}");
            }
            other => panic!("{other:?}"),
        }
        let on = Config::from_toml_str(&format!("{text}[network]\nhosts = \"netns\"\n")).unwrap();
        assert_eq!(on.network.hosts, super::Hosts::Netns);
    }

    #[test]
    fn loopback_is_the_default_and_unknown_hosts_are_refused() {
        let c = Config::from_toml_str(&three_agents("n", 50)).unwrap();
        assert_eq!(c.network.hosts, super::Hosts::Loopback);
        let e = Config::from_toml_str(&format!(
            "{}[network]\nhosts = \"docker\"\n",
            three_agents("n", 50)
        ))
        .unwrap_err()
        .to_string();
        assert!(e.contains("docker") && e.contains("netns"), "{e}");
    }
}
