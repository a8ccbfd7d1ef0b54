//! The end-to-end suite: the real binaries as separate processes over real Zenoh on loopback
//! (and in network namespaces, `netns`), with the real clients we did not write (Python
//! `eclipse-zenoh` and `mcap`, npm `@foxglove/*`). Each file beside this one is one area's
//! tests, and `common/` their helpers.
//!
//! One test binary, not one per file: the helpers and the report types they read are compiled
//! and linked once instead of once a file, which is most of what the suite cost to build on
//! top of the product. Run one area with `cargo test --release --test e2e faults::`.

mod common;

mod by_hand;
mod campaign;
mod claims;
mod cli;
mod compare;
mod failover;
mod faults;
mod foxglove;
mod full_disk;
mod hostile;
mod launcher;
mod lowlatency;
mod monitor_restart;
mod netns;
mod netns_run;
mod paper_configs;
mod partial_view;
mod python_interop;
mod python_kit;
mod ros2;
mod router;
mod security;
mod sweep;
mod unicycle;
