//! One simulation step of FACA on the `circle` preset, at several sizes,
//! in agent-steps per second.
//!
//! `cargo bench -p faca-planners --bench step`. Planning runs on rayon's
//! global pool: all cores unless `RAYON_NUM_THREADS` says otherwise.
//!
//! Two states are timed, each 20 steps after the start: `sparse`, the
//! preset (robots 5 m apart on the circle, no conflicts), and `crowded`,
//! the same robots on a circle 5x smaller (1 m apart, each in conflict
//! with its neighbours, dialogues under way). Every sample gets a fresh
//! simulation, so no sample times a finished run.

use divan::{Bencher, counter::ItemsCount};
use faca_core::negotiation::Negotiator;
use faca_core::presets::Preset;
use faca_core::sim::Simulation;
use faca_negotiation::{NoNegotiation, RuleNegotiator};
use faca_planners::Faca;

fn main() {
    divan::main();
}

fn sim(n: usize, crowded: bool, rule: bool) -> Simulation<Faca> {
    let mut s = Preset::Circle.build(n);
    let shrink = if crowded { 0.2 } else { 1.0 };
    for a in &mut s.agents {
        a.start *= shrink;
        a.goal = -a.start;
    }
    let neg: Box<dyn Negotiator> = if rule {
        Box::new(RuleNegotiator)
    } else {
        Box::new(NoNegotiation)
    };
    let mut sim = Simulation::new(s, Faca::default(), neg, 0).expect("valid preset");
    for _ in 0..20 {
        sim.step();
    }
    sim
}

fn bench(bencher: Bencher, n: usize, crowded: bool, rule: bool) {
    bencher
        .counter(ItemsCount::new(n))
        .with_inputs(|| sim(n, crowded, rule))
        .bench_local_refs(|s| s.step());
}

#[divan::bench(args = [100, 1_000, 10_000], sample_count = 20, sample_size = 1)]
fn sparse_rule(bencher: Bencher, n: usize) {
    bench(bencher, n, false, true);
}

#[divan::bench(args = [100, 1_000, 10_000], sample_count = 20, sample_size = 1)]
fn sparse_none(bencher: Bencher, n: usize) {
    bench(bencher, n, false, false);
}

#[divan::bench(args = [100, 1_000, 10_000], sample_count = 20, sample_size = 1)]
fn crowded_rule(bencher: Bencher, n: usize) {
    bench(bencher, n, true, true);
}

#[divan::bench(args = [100, 1_000, 10_000], sample_count = 20, sample_size = 1)]
fn crowded_none(bencher: Bencher, n: usize) {
    bench(bencher, n, true, false);
}
