//! The math of one agent's tick, O(N) against the paper's O(N^2) pair sums.
//!
//! For n = 3 .. 1024 agents: the pattern fit alone (`fit` against `reference::alpha_and_scale`)
//! and the fit plus one control command (eq. 17), which is what an agent computes per
//! observation. Run with `cargo bench -p enclose-core --bench pattern_fit`; BENCHMARKS.md
//! has the latest numbers and the ratio at n = 1024.

#![allow(missing_docs)]

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use enclose_core::control::{Controller, Variant};
use enclose_core::pattern::Pattern;
use enclose_core::pattern_fit::{self, reference, PatternFit};
use enclose_core::{rotate, Vec2};

const SIZES: [usize; 5] = [3, 8, 32, 128, 1024];

/// A ring pattern of `n` agents and a perturbed, rotated, scaled copy of it as seen by agent 0
/// (its own entry zero), with the target near the ring's centre.
fn scene(n: usize) -> (Pattern, Vec<Vec2>, Vec2) {
    let ring: Vec<Vec2> = (0..n)
        .map(|i| {
            let a = std::f64::consts::TAU * i as f64 / n as f64;
            Vec2::new(a.cos(), a.sin())
        })
        .collect();
    let pattern = Pattern::new(&ring).expect("a ring is a valid pattern");
    // A fixed, cheap pseudo-random perturbation (no RNG dependency, same every run).
    let wobble = |i: usize| ((i as f64 * 12.9898).sin() * 43758.5453).fract() * 0.1;
    let world: Vec<Vec2> = ring
        .iter()
        .enumerate()
        .map(|(i, c)| rotate(*c, 0.7) * 1.3 + Vec2::new(wobble(i), wobble(i + n)))
        .collect();
    let own = world[0];
    let seen: Vec<Vec2> = world.iter().map(|q| q - own).collect();
    let target = Vec2::new(0.05, -0.02) - own;
    (pattern, seen, target)
}

/// The O(N^2) path's fit, in the same shape as the fast one (`P`, `P_perp` follow from
/// `alpha_o` and `s_o`, so the pair sums run once for the angle and once for the scale, as
/// the reference is written).
fn reference_fit(pattern: &Pattern, agents: &[Vec2], target: Vec2) -> PatternFit {
    let (alpha_o, s_o) = reference::alpha_and_scale(pattern, agents, target);
    let k = s_o * pattern.c_s();
    PatternFit {
        p: k * alpha_o.cos(),
        p_perp: k * alpha_o.sin(),
        alpha_o,
        s_o,
    }
}

fn bench_fit(c: &mut Criterion) {
    let mut group = c.benchmark_group("fit");
    for n in SIZES {
        let (pattern, agents, target) = scene(n);
        group.bench_with_input(BenchmarkId::new("fast", n), &n, |b, _| {
            b.iter(|| pattern_fit::fit(black_box(&pattern), black_box(&agents)).unwrap())
        });
        group.bench_with_input(BenchmarkId::new("reference", n), &n, |b, _| {
            b.iter(|| {
                reference::alpha_and_scale(
                    black_box(&pattern),
                    black_box(&agents),
                    black_box(target),
                )
            })
        });
    }
    group.finish();
}

fn bench_command(c: &mut Criterion) {
    let controller = Controller::new(Variant::Fixed, 1.0, 0.0, 0.01).expect("valid law");
    let mut group = c.benchmark_group("fit+command");
    for n in SIZES {
        let (pattern, agents, target) = scene(n);
        group.bench_with_input(BenchmarkId::new("fast", n), &n, |b, _| {
            b.iter(|| {
                let f = pattern_fit::fit(black_box(&pattern), black_box(&agents)).unwrap();
                controller.command(&pattern, 0, &f, black_box(target))
            })
        });
        group.bench_with_input(BenchmarkId::new("reference", n), &n, |b, _| {
            b.iter(|| {
                let f = reference_fit(black_box(&pattern), black_box(&agents), black_box(target));
                controller.command(&pattern, 0, &f, black_box(target))
            })
        });
    }
    group.finish();
}

fn config() -> Criterion {
    Criterion::default()
        .sample_size(30)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
}

criterion_group! {
    name = benches;
    config = config();
    targets = bench_fit, bench_command
}
criterion_main!(benches);
