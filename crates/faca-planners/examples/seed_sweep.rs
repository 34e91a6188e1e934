//! Runs presets x robot counts x planners x negotiators over seeds `0..N`
//! and prints a Markdown table of means (the README's tables come from it).
//!
//! ```text
//! cargo run --release -p faca-planners --example seed_sweep -- \
//!     [--seeds 100] [--planners faca,apf] [--presets free,gap] [--agents 4,8] [--negotiators rule,none]
//! ```
//!
//! The experiment runner (`faca experiment`) will supersede this.

use std::str::FromStr;

use faca_core::metrics::Metrics;
use faca_core::negotiation::Negotiator;
use faca_core::presets::Preset;
use faca_negotiation::{NoNegotiation, RuleNegotiator};
use faca_planners::{PlannerKind, RunToEnd, with_simulation};
use rayon::prelude::*;

fn list<T: FromStr>(args: &[String], flag: &str, default: &str) -> Vec<T>
where
    T::Err: std::fmt::Debug,
{
    let raw = args
        .iter()
        .position(|a| a == flag)
        .and_then(|i| args.get(i + 1))
        .map_or(default, String::as_str);
    raw.split(',')
        .map(|s| s.parse().unwrap_or_else(|e| panic!("{flag} {s}: {e:?}")))
        .collect()
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let seeds: Vec<u64> = list(&args, "--seeds", "100");
    let seeds = seeds[0];
    let planners: Vec<PlannerKind> = list(&args, "--planners", "faca");
    let presets: Vec<Preset> = list(&args, "--presets", "free,obstacle,gap,circle");
    let agents: Vec<usize> = list(&args, "--agents", "4,8");
    let negotiators: Vec<String> = list(&args, "--negotiators", "rule,none");
    println!(
        "| preset | n | planner | negotiation | success | TTG (s) | makespan (s) | MMD (m) | collisions | fallbacks | priority order | Kendall tau |"
    );
    println!("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    for &preset in &presets {
        for &n in &agents {
            for &planner in &planners {
                for neg in &negotiators {
                    let runs: Vec<Metrics> = (0..seeds)
                        .into_par_iter()
                        .map(|seed| {
                            let negotiator: Box<dyn Negotiator> = match neg.as_str() {
                                "rule" => Box::new(RuleNegotiator),
                                _ => Box::new(NoNegotiation),
                            };
                            with_simulation(planner, preset.build(n), negotiator, seed, RunToEnd)
                                .expect("valid preset")
                                .metrics
                        })
                        .collect();
                    let mean = |f: &dyn Fn(&Metrics) -> Option<f64>| {
                        let v: Vec<f64> = runs.iter().filter_map(f).collect();
                        if v.is_empty() {
                            "-".to_string()
                        } else {
                            format!("{:.2}", v.iter().sum::<f64>() / v.len() as f64)
                        }
                    };
                    let count = |f: &dyn Fn(&Metrics) -> bool| runs.iter().filter(|m| f(m)).count();
                    println!(
                        "| {preset} | {n} | {planner} | {neg} | {}/{seeds} | {} | {} | {} | {} | {} | {:.0}% | {} |",
                        count(&|m| m.success),
                        mean(&|m| m.ttg_mean),
                        mean(&|m| m.makespan),
                        mean(&|m| m.mmd),
                        runs.iter().map(|m| m.collisions).sum::<usize>(),
                        runs.iter().map(|m| m.planner_fallbacks).sum::<usize>(),
                        100.0 * count(&|m| m.priority_order_match) as f64 / seeds as f64,
                        mean(&|m| m.kendall_tau),
                    );
                }
            }
        }
    }
}
