//! What a successor monitor recovered ([`crate::recovery`] asks for it), as data the analysis
//! keeps and turns into the report's [`Takeover`]. Apart from the asking so that the
//! analysis, which holds it, depends on no intake or session.

use enclose_core::contracts::report::{Takeover, TickSpan};

/// What a successor recovered: the world's ring and the span of the states let in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Recovery {
    /// `[monitor] recovery_ticks`, its default filled in.
    pub ring_ticks: u64,
    /// The recovered states let in, if any.
    pub recovered: Option<TickSpan>,
}

impl Recovery {
    /// The report's account, `first_seen` the first tick the analysis saw: the ticks
    /// before it, if any, were seen by no monitor of this report.
    pub fn takeover(&self, first_seen: Option<u64>) -> Takeover {
        Takeover {
            ring_ticks: self.ring_ticks,
            recovered: self.recovered,
            lost: first_seen.filter(|&f| f > 0).map(|f| TickSpan {
                first: 0,
                last: f - 1,
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_ticks_before_the_first_seen_are_lost() {
        let r = Recovery {
            ring_ticks: 100,
            recovered: Some(TickSpan {
                first: 40,
                last: 139,
            }),
        };
        let t = r.takeover(Some(40));
        assert_eq!(t.lost, Some(TickSpan { first: 0, last: 39 }));
        assert_eq!(t.lost.unwrap().ticks(), 40);
        assert_eq!(r.takeover(Some(0)).lost, None, "covered from tick 0");
        assert_eq!(
            r.takeover(None).lost,
            None,
            "nothing seen: the run is incomplete"
        );
    }
}
