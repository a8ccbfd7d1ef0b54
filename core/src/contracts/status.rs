//! See [the contracts](super).
