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
use faca_core::planner::Planner;
use faca_core::presets::Preset;
use faca_core::sim::Simulation;
use faca_negotiation::{NoNegotiation, RuleNegotiator};
use faca_planners::{Apf, Faca, Mpc, Orca, Ripna};

fn main() {
    divan::main();
}

fn sim(n: usize, crowded: bool, rule: bool) -> Simulation<Faca> {
    sim_with(Faca::default(), n, crowded, rule)
}

fn sim_with<P: Planner>(planner: P, n: usize, crowded: bool, rule: bool) -> Simulation<P> {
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
    let mut sim = Simulation::new(s, planner, neg, 0).expect("valid preset");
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

/// Every planner on the crowded circle without negotiation: the cost of
/// the planner itself per agent-step (MPC only at 100: a convex solve per
/// agent and step).
mod planners {
    use super::*;

    fn each<P: Planner + Clone + 'static>(bencher: Bencher, planner: P, n: usize) {
        bencher
            .counter(ItemsCount::new(n))
            .with_inputs(|| sim_with(planner.clone(), n, true, false))
            .bench_local_refs(|s| s.step());
    }

    #[divan::bench(args = [100, 1_000, 10_000], sample_count = 20, sample_size = 1)]
    fn faca(bencher: Bencher, n: usize) {
        each(bencher, Faca::default(), n);
    }

    #[divan::bench(args = [100, 1_000, 10_000], sample_count = 20, sample_size = 1)]
    fn apf(bencher: Bencher, n: usize) {
        each(bencher, Apf::default(), n);
    }

    #[divan::bench(args = [100, 1_000, 10_000], sample_count = 20, sample_size = 1)]
    fn ripna(bencher: Bencher, n: usize) {
        each(bencher, Ripna::default(), n);
    }

    #[divan::bench(args = [100, 1_000, 10_000], sample_count = 20, sample_size = 1)]
    fn orca(bencher: Bencher, n: usize) {
        each(bencher, Orca::default(), n);
    }

    #[divan::bench(args = [100], sample_count = 10, sample_size = 1)]
    fn mpc(bencher: Bencher, n: usize) {
        each(bencher, Mpc::default(), n);
    }
}
