//! What the world's ring of recent states (`[monitor] recovery_ticks`) costs per tick: one
//! `RecentStates::keep` of the state just encoded, in a full ring of 1000 (the default at
//! dt = 0.01 s), beside what the world already does with that state each tick (encoding and
//! sealing it, `wire::encode_into`). For n = 4, 16 and 64 agents, each state relaying one
//! telemetry entry per agent. Run with `cargo bench -p enclose-world --bench recent`;
//! BENCHMARKS.md has the latest numbers.

#![allow(missing_docs)]

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use enclose_core::wire::{self, Header, NodeId, RunKey, State, Telemetry};
use enclose_world::recent::RecentStates;

const SIZES: [usize; 3] = [4, 16, 64];
const RING: usize = 1000;

/// A state of tick 100 of `n` agents, relaying one telemetry entry of each.
fn state(n: usize) -> State {
    let per = |i: usize| i as f64 * 0.37 + 0.1;
    State {
        header: Header::new(NodeId::World, 100, 100),
        t: 1.0,
        target: [0.3, -0.2],
        agents: (0..n).map(|i| [per(i), -per(i)]).collect(),
        velocities: (0..n).map(|i| [0.01 * per(i), 0.02]).collect(),
        scales: vec![1.0; n],
        frames: (0..n).map(per).collect(),
        missed: vec![],
        command_age: vec![1; n],
        rejected: 0,
        headings: Vec::new(),
        saturated: Vec::new(),
        telemetry: (0..n as u32)
            .map(|k| Telemetry {
                header: Header::new(NodeId::Agent(k), 99, 99),
                alpha_o: 0.7,
                s_o: 1.1,
                rejected: 0,
                degenerate: 0,
                exclusions: Vec::new(),
            })
            .collect(),
        last: false,
    }
}

fn per_tick(c: &mut Criterion) {
    let key = RunKey([7; 16]);
    let state_key = "enclose/bench/state";
    let mut group = c.benchmark_group("state_per_tick");
    group.measurement_time(Duration::from_secs(3));
    for n in SIZES {
        let s = state(n);
        let mut buf = Vec::new();
        wire::encode_into(&s, &key, state_key, &mut buf).unwrap();
        // The parameter names the team and the state's size.
        let label = format!("{n} agents, {} B", buf.len());
        group.bench_with_input(BenchmarkId::new("encode", &label), &s, |b, s| {
            b.iter(|| wire::encode_into(black_box(s), &key, state_key, &mut buf).unwrap())
        });
        let mut ring = RecentStates::new(RING);
        for _ in 0..RING {
            ring.keep(&buf);
        }
        group.bench_with_input(BenchmarkId::new("keep", &label), &buf, |b, bytes| {
            b.iter(|| ring.keep(black_box(bytes)))
        });
    }
    group.finish();
}

criterion_group!(benches, per_tick);
criterion_main!(benches);
