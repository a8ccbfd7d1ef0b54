//! An agent that moves wrong on purpose: a `wrong-law` fault of the run that hits it, or a
//! law given on the command line (`--law`) in a failover run. From its start tick to its end
//! it commands by the other law (on its whole observation, with the run's full pattern, as a
//! plain agent of that law would) or at a constant velocity in its own frame, whatever the
//! run's law and its own failover say. It lies about nothing else: its report is honest.

use enclose_core::config::Config;
use enclose_core::faults::{FaultKind, Wrong};
use enclose_core::law::{Law, LawConfigError, LawError, LawSpec, Sight};
use enclose_core::Vec2;

/// How a liar moves while it lies.
#[derive(Debug)]
enum How {
    Law(Box<dyn Law>),
    Velocity(Vec2),
}

/// The ticks `[start, end)` an agent lies, and how.
#[derive(Debug)]
pub struct Liar {
    spans: Vec<(u64, u64, How)>,
}

impl Liar {
    /// Agent `agent_id`'s lies in `config`: its `wrong-law` faults, and `command_line`, a law
    /// given on the command line that it runs from the first tick (none: no lies).
    pub fn of(
        config: &Config,
        agent_id: usize,
        command_line: Option<&LawSpec>,
    ) -> Result<Option<Self>, LawConfigError> {
        let mut spans = Vec::new();
        if let Some(spec) = command_line {
            spans.push((0, u64::MAX, How::Law(spec.build()?)));
        }
        for f in config
            .faults
            .iter()
            .filter(|f| f.agents.contains(&agent_id))
        {
            let how = match &f.kind {
                FaultKind::WrongLaw(Wrong::Law { name, dalpha }) => How::Law(
                    config
                        .law
                        .with_overrides(Some(name), None, *dalpha)?
                        .build()?,
                ),
                FaultKind::WrongLaw(Wrong::Velocity(v)) => How::Velocity(Vec2::new(v[0], v[1])),
                _ => continue,
            };
            spans.push((f.start_tick, f.end_tick, how));
        }
        Ok((!spans.is_empty()).then_some(Self { spans }))
    }

    /// The ticks `[from, to)` it lies.
    pub fn spans(&self) -> impl Iterator<Item = (u64, u64)> + '_ {
        self.spans.iter().map(|(s, e, _)| (*s, *e))
    }

    /// Whether it lies at `tick`.
    pub fn lies_at(&self, tick: u64) -> bool {
        self.spans.iter().any(|(s, e, _)| (*s..*e).contains(&tick))
    }

    /// Its command at `sight`'s tick, if it lies then: the first span that covers the tick.
    pub fn command(&mut self, sight: &Sight<'_>) -> Option<Result<Vec2, LawError>> {
        let (_, _, how) = self
            .spans
            .iter_mut()
            .find(|(s, e, _)| (*s..*e).contains(&sight.tick))?;
        Some(match how {
            How::Law(law) => law.command(sight),
            How::Velocity(v) => Ok(*v),
        })
    }
}
