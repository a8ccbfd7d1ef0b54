//! `wrong-law`: an agent that lies about nothing but moves wrong, carried out by the agent
//! itself: from the fault's start it commands by another law of the registry, or at a
//! constant velocity in its own frame.

use super::options::{Built, Options};
use super::{invalid, Fault, FaultError, FaultKind};
use crate::law::LawSpec;

/// How a `wrong-law` agent moves.
#[derive(Debug, Clone, PartialEq)]
pub enum Wrong {
    /// By another registered law (the run's gain; `dalpha` if given, else the run's).
    Law {
        /// Its name in the law registry.
        name: String,
        /// Its `dalpha`, rad.
        dalpha: Option<f64>,
    },
    /// At a constant velocity, in the agent's own frame and units.
    Velocity([f64; 2]),
}

/// Another law (checked against the run's law by `validate_wrong_laws`) or a velocity.
pub(super) fn build(o: &Options) -> Result<Built, FaultError> {
    let raw = o.raw;
    let wrong = match (&raw.law, raw.velocity) {
        (Some(_), Some(_)) => {
            return Err(invalid(
                o.i,
                "velocity",
                "give `law` or `velocity`, not both",
            ))
        }
        (None, None) => return Err(invalid(
            o.i,
            "law",
            "is required by kind `wrong-law` (or `velocity = [vx, vy]`, in the agent's own frame)",
        )),
        (Some(name), None) => Wrong::Law {
            name: name.clone(),
            dalpha: raw.dalpha,
        },
        (None, Some(v)) => {
            if raw.dalpha.is_some() {
                return Err(invalid(o.i, "dalpha", "goes with `law`, not `velocity`"));
            }
            if !v.iter().all(|x| x.is_finite()) {
                return Err(invalid(o.i, "velocity", "must be finite"));
            }
            Wrong::Velocity(v)
        }
    };
    o.with(FaultKind::WrongLaw(wrong))
}

/// Every `wrong-law` fault's law builds from the run's (its gain, the fault's `dalpha`):
/// bad names and parameters fail at load, naming `faults[i].law` or `faults[i].dalpha`.
pub(crate) fn validate_wrong_laws(faults: &[Fault], law: &LawSpec) -> Result<(), FaultError> {
    for f in faults {
        if let FaultKind::WrongLaw(Wrong::Law { name, dalpha }) = &f.kind {
            law.with_overrides(Some(name), None, *dalpha).map_err(|e| {
                let key = if e.key.ends_with("dalpha") {
                    "dalpha"
                } else {
                    "law"
                };
                invalid(f.index, key, format!("`{}`: {}", e.key, e.message))
            })?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::super::tests::{key_of, with};

    /// `wrong-law`: another law of the registry, built from the run's with the fault's
    /// `dalpha`, or a constant velocity; the agent carries it out.
    #[test]
    fn a_wrong_law_is_another_law_or_a_velocity() {
        use super::super::{Actor, FaultKind, Wrong};
        let c = with(
            "kind = \"wrong-law\"\nstart = 1.0\nagents = [2]\nlaw = \"rotating\"\ndalpha = 0.05",
        )
        .unwrap();
        let f = &c.faults[0];
        assert_eq!(
            (f.start_tick, f.end_tick, f.agents.clone()),
            (100, 1001, vec![2])
        );
        assert_eq!(
            f.kind,
            FaultKind::WrongLaw(Wrong::Law {
                name: "rotating".into(),
                dalpha: Some(0.05)
            })
        );
        assert_eq!(f.kind.actor(), Actor::Agent);
        assert!(f.kind.disturbs_motion());
        let c = with("kind = \"wrong-law\"\nstart = 1.0\nvelocity = [0.1, -0.2]").unwrap();
        assert_eq!(
            c.faults[0].kind,
            FaultKind::WrongLaw(Wrong::Velocity([0.1, -0.2]))
        );
        for (fault, key) in [
            ("kind = \"wrong-law\"\nstart = 1.0", "faults[0].law"),
            (
                "kind = \"wrong-law\"\nstart = 1.0\nlaw = \"fixed\"\nvelocity = [0.0, 1.0]",
                "faults[0].velocity",
            ),
            (
                "kind = \"wrong-law\"\nstart = 1.0\nvelocity = [0.0, 1.0]\ndalpha = 0.1",
                "faults[0].dalpha",
            ),
            (
                "kind = \"wrong-law\"\nstart = 1.0\nvelocity = [nan, 1.0]",
                "faults[0].velocity",
            ),
            (
                "kind = \"wrong-law\"\nstart = 1.0\nlaw = \"spinning\"",
                "faults[0].law",
            ),
            (
                "kind = \"wrong-law\"\nstart = 1.0\nlaw = \"rotating\"",
                "faults[0].dalpha",
            ),
            (
                "kind = \"wrong-law\"\nstart = 1.0\nlaw = \"rotating\"\ndalpha = 2.0",
                "faults[0].dalpha",
            ),
            (
                "kind = \"freeze\"\nstart = 1.0\nlaw = \"fixed\"",
                "faults[0].law",
            ),
        ] {
            assert_eq!(key_of(fault), key, "{fault}");
        }
    }
}
