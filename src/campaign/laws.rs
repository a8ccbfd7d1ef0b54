//! A campaign's `[law.<name>]` tables: the `[law]` of the runs of each law that takes one
//! (`encircle`), from the campaign and, over it, from a scenario. Such a law's runs have no
//! `swarm.gain` or `swarm.dalpha` (they are the paper's laws' parameters); the paper's laws
//! keep the base's gain and get the campaign's `dalpha` (the rotating ones), as before.

use anyhow::{bail, Result};

/// The `[law]` keys the campaign's and the scenario's `law` tables give the runs of `law`
/// (none if neither has a `law.<law>` table). Each key of those tables must be a table
/// named after one of the campaign's `laws`.
pub fn given(
    campaign: &toml::Table,
    scenario: &toml::Table,
    laws: &[String],
    law: &str,
) -> Result<Option<toml::Table>> {
    let mut out: Option<toml::Table> = None;
    for tables in [campaign, scenario] {
        for (name, v) in tables {
            let toml::Value::Table(keys) = v else {
                bail!(
                    "`law.{name}`: a campaign's [law] is per law: write `[law.<name>]` (e.g. `[law.encircle]`) with `{name} = ...` under it"
                );
            };
            if !laws.iter().any(|l| l == name) {
                bail!(
                    "`law.{name}`: `{name}` is not one of the campaign's `laws` ({}): name a law it runs",
                    laws.join(", ")
                );
            }
            if name == law {
                out.get_or_insert_with(toml::Table::new)
                    .extend(keys.iter().map(|(k, v)| (k.clone(), v.clone())));
            }
        }
    }
    Ok(out)
}

/// Set the run's `swarm` table for `law` (already set as `swarm.law`'s old value, the
/// base's), and return its `[law]`: with `given` keys, the base's `[law]` if the base runs
/// this law, then those keys, and no gain or dalpha; without, the base's `[law]` for the
/// base's own law only, and `dalpha` for a law other than `fixed`.
pub fn apply(
    swarm: &mut toml::Table,
    base_params: toml::Table,
    given: Option<toml::Table>,
    law: &str,
    dalpha: Option<f64>,
) -> Option<toml::Table> {
    let base_law = swarm.get("law").and_then(|l| l.as_str()) == Some(law);
    swarm.insert("law".into(), toml::Value::String(law.into()));
    match given {
        Some(keys) => {
            let mut params = if base_law {
                base_params
            } else {
                toml::Table::new()
            };
            params.extend(keys);
            swarm.remove("gain");
            swarm.remove("dalpha");
            Some(params)
        }
        None => {
            if let (true, Some(d)) = (law != "fixed", dalpha) {
                swarm.insert("dalpha".into(), toml::Value::Float(d));
            }
            (base_law && !base_params.is_empty()).then_some(base_params)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(text: &str) -> toml::Table {
        toml::from_str(text).unwrap()
    }

    /// A fixed base run as `encircle` with the campaign's [law.encircle] and the scenario's
    /// over it, without gain or dalpha; as `rotating-sampled` with the campaign's dalpha and
    /// no [law].
    #[test]
    fn each_law_gets_its_own_parameters() {
        let laws = ["rotating-sampled".to_string(), "encircle".to_string()];
        let campaign = table("[encircle]\nradius = 1.5\nk_radius = 1.0\nk_phase = 1.0\n");
        let scenario = table("encircle = { k_phase = 0.5 }\n");
        let base = || table("law = \"fixed\"\ngain = 1.0\ndalpha = 0.2\n");
        let given = given(&campaign, &scenario, &laws, "encircle").unwrap();
        let mut swarm = base();
        let params = apply(&mut swarm, toml::Table::new(), given, "encircle", Some(0.3)).unwrap();
        assert_eq!(swarm, table("law = \"encircle\"\n"));
        assert_eq!(
            params,
            table("radius = 1.5\nk_radius = 1.0\nk_phase = 0.5\n")
        );
        let none = super::given(&campaign, &scenario, &laws, "rotating-sampled").unwrap();
        let mut swarm = base();
        let params = apply(
            &mut swarm,
            table("radius = 2.0"),
            none,
            "rotating-sampled",
            Some(0.3),
        );
        assert_eq!(
            params, None,
            "an encircle base's [law] is not a rotating run's"
        );
        assert_eq!(
            swarm,
            table("law = \"rotating-sampled\"\ngain = 1.0\ndalpha = 0.3\n")
        );
    }

    /// A flat [law] key, or a table for a law the campaign does not run, is refused naming
    /// the key.
    #[test]
    fn law_tables_are_per_law_of_the_campaign() {
        let laws = ["encircle".to_string()];
        let e = given(
            &table("radius = 1.5"),
            &toml::Table::new(),
            &laws,
            "encircle",
        );
        assert!(e
            .unwrap_err()
            .to_string()
            .contains("`law.radius`: a campaign's [law] is per law"));
        let e = given(
            &table("[fixd]\nx = 1"),
            &toml::Table::new(),
            &laws,
            "encircle",
        );
        assert!(e
            .unwrap_err()
            .to_string()
            .contains("`law.fixd`: `fixd` is not one of the campaign's `laws`"));
    }
}
