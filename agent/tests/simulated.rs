//! The agents in a pure in-process lockstep simulation (`sim/`): every agent a real `Brain`,
//! no processes and no Zenoh. One test binary for the tests and the probe, which share it.

mod sim;

mod failover;
mod failover_probe;
