//! Runs every preset with 4 and 8 robots, rule and no negotiation, over
//! seeds `0..N` (default 100) and prints the README's results table.
//!
//! `cargo run --release -p faca-planners --example seed_sweep -- 100`

use faca_core::negotiation::Negotiator;
use faca_core::presets::Preset;
use faca_core::sim::Simulation;
use faca_negotiation::{NoNegotiation, RuleNegotiator};
use faca_planners::Faca;
use rayon::prelude::*;

fn main() {
    let seeds: u64 = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(100);
    println!(
        "| preset | n | negotiation | success | TTG (s) | makespan (s) | MMD (m) | priority order | Kendall tau |"
    );
    println!("| --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    for preset in Preset::ALL {
        for n in [4, 8] {
            for rule in [true, false] {
                let runs: Vec<_> = (0..seeds)
                    .into_par_iter()
                    .map(|seed| {
                        let neg: Box<dyn Negotiator> = if rule {
                            Box::new(RuleNegotiator)
                        } else {
                            Box::new(NoNegotiation)
                        };
                        Simulation::new(preset.build(n), Faca::default(), neg, seed)
                            .expect("valid preset")
                            .run()
                            .metrics
                    })
                    .collect();
                let k = runs.len() as f64;
                let mean = |f: &dyn Fn(&faca_core::metrics::Metrics) -> Option<f64>| {
                    let v: Vec<f64> = runs.iter().filter_map(f).collect();
                    if v.is_empty() {
                        "-".to_string()
                    } else {
                        format!("{:.2}", v.iter().sum::<f64>() / v.len() as f64)
                    }
                };
                let success = runs.iter().filter(|m| m.success).count();
                let order = runs.iter().filter(|m| m.priority_order_match).count() as f64;
                println!(
                    "| {preset} | {n} | {} | {success}/{seeds} | {} | {} | {} | {:.0}% | {} |",
                    if rule { "rule" } else { "none" },
                    mean(&|m| m.ttg_mean),
                    mean(&|m| m.makespan),
                    mean(&|m| m.mmd),
                    100.0 * order / k,
                    mean(&|m| m.kendall_tau),
                );
            }
        }
    }
}
