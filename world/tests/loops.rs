//! The world's two loops, lockstep and realtime, driven in-process through a fake link
//! (`fake/`): one test binary for both, which share the fake.

mod fake;

mod lockstep;
mod realtime;
