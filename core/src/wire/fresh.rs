//! Freshness: the receiver's rule against replays, what the [seal](super::seal) cannot
//! tell. A sealed message is genuine, but a copy of a genuine message
//! is genuine too: on each key a receiver admits a tick only if it is newer than the
//! newest it admitted, so a replayed, duplicated or reordered message changes nothing.
//!
//! Only sealed messages move the reference, so no message from outside the run can
//! poison it, and [`Limits`](super::Limits) bounds every tick by the run's last.

/// How a message's tick compares with the newest admitted on its key.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fresh {
    /// Newer than anything admitted: admitted.
    New,
    /// The same tick as the newest admitted (a duplicate).
    Same,
    /// Older than the newest admitted (a replay or a late, reordered message).
    Older,
}

/// The newest tick admitted on one key.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Newest(Option<u64>);

impl Newest {
    /// Compare `tick` with the newest admitted, and admit it if it is newer.
    pub fn admit(&mut self, tick: u64) -> Fresh {
        match self.0 {
            Some(t) if tick < t => Fresh::Older,
            Some(t) if tick == t => Fresh::Same,
            _ => {
                self.0 = Some(tick);
                Fresh::New
            }
        }
    }

    /// Compare without admitting.
    pub fn compare(&self, tick: u64) -> Fresh {
        match self.0 {
            Some(t) if tick < t => Fresh::Older,
            Some(t) if tick == t => Fresh::Same,
            _ => Fresh::New,
        }
    }

    /// The newest tick admitted, if any.
    pub fn tick(&self) -> Option<u64> {
        self.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_newer_ticks_are_admitted() {
        let mut n = Newest::default();
        assert_eq!(n.compare(3), Fresh::New);
        assert_eq!(n.admit(3), Fresh::New);
        assert_eq!(n.admit(3), Fresh::Same);
        assert_eq!(n.admit(2), Fresh::Older);
        assert_eq!(n.admit(0), Fresh::Older);
        assert_eq!(n.tick(), Some(3));
        assert_eq!(n.admit(4), Fresh::New);
        assert_eq!(n.tick(), Some(4));
    }
}
