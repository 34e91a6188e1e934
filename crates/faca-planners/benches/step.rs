//! One simulation step of FACA on the `circle` preset, at several sizes.
//! Throughput is reported in agent-steps per second.
//!
//! Run with `cargo bench -p faca-planners --bench step`; add
//! `-- --threads 1` style divan flags as needed. Planning runs on rayon's
//! global pool (all cores unless `RAYON_NUM_THREADS` is set).

use divan::{Bencher, counter::ItemsCount};
use faca_core::presets::Preset;
use faca_core::sim::Simulation;
use faca_negotiation::{NoNegotiation, RuleNegotiator};
use faca_planners::Faca;

fn main() {
    divan::main();
}

fn warmed(n: usize, rule: bool) -> Simulation<Faca> {
    let s = Preset::Circle.build(n);
    let neg: Box<dyn faca_core::negotiation::Negotiator> = if rule {
        Box::new(RuleNegotiator)
    } else {
        Box::new(NoNegotiation)
    };
    let mut sim = Simulation::new(s, Faca::default(), neg, 0).expect("valid preset");
    // Get everybody moving before measuring.
    for _ in 0..20 {
        sim.step();
    }
    sim
}

#[divan::bench(args = [100, 1_000, 10_000], sample_count = 30)]
fn faca_step_rule(bencher: Bencher, n: usize) {
    let mut sim = warmed(n, true);
    bencher
        .counter(ItemsCount::new(n))
        .bench_local(|| sim.step());
}

#[divan::bench(args = [100, 1_000, 10_000], sample_count = 30)]
fn faca_step_none(bencher: Bencher, n: usize) {
    let mut sim = warmed(n, false);
    bencher
        .counter(ItemsCount::new(n))
        .bench_local(|| sim.step());
}
