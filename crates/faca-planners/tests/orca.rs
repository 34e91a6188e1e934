//! ORCA in the simulator: the classic RVO2 settings, checked on whole runs.

use faca_core::geometry::Vec2;
use faca_core::negotiation::Negotiator;
use faca_core::presets::Preset;
use faca_core::result::RunResult;
use faca_core::scenario::{AgentSpec, Scenario};
use faca_core::sim::Simulation;
use faca_core::world::Obstacle;
use faca_negotiation::{NoNegotiation, RuleNegotiator};
use faca_planners::{Orca, OrcaParams};
use rayon::prelude::*;

mod common;

fn agent(id: u32, start: [f64; 2], goal: [f64; 2], radius: f64) -> AgentSpec {
    AgentSpec {
        radius,
        ..common::agent(id, start, goal)
    }
}

/// A free world with the given agents; agents see as far as ORCA's
/// default neighbour distance (15 m).
fn scenario(name: &str, agents: Vec<AgentSpec>) -> Scenario {
    let mut s = common::scenario(name, agents);
    s.sim.sensing_range = 15.0;
    s
}

fn run_with(s: Scenario, orca: Orca, neg: Box<dyn Negotiator>, seed: u64) -> RunResult {
    Simulation::new(s, orca, neg, seed)
        .expect("valid scenario")
        .run()
}

fn run(s: Scenario) -> RunResult {
    run_with(s, rvo2(), Box::new(NoNegotiation), 0)
}

fn assert_clean(r: &RunResult) {
    let m = &r.metrics;
    assert!(m.success, "{m:?}");
    assert_eq!(m.collisions, 0, "{:?}", r.safety_events);
    assert_eq!(m.arrived, m.agents);
    assert_eq!(m.invalid_commands, 0);
    assert_eq!(m.planner_fallbacks, 0, "ORCA never reports a fallback");
}

/// ORCA keeping 1 cm of clearance. Exact ORCA chooses the least change of
/// velocity, which puts the relative velocity on the edge of the velocity
/// obstacle: the agents graze at exactly `r_i + r_j`, and the simulator's
/// continuous-time check, which has no slack, then counts a collision
/// whenever rounding lands on the wrong side (see
/// `exact_orca_grazes_at_the_combined_radius`).
/// ORCA exactly as RVO2 (faca's default adds a 0.15 m margin).
fn rvo2() -> Orca {
    Orca::new(OrcaParams {
        margin: 0.0,
        detour_obstacles: false,
        ..Default::default()
    })
    .expect("valid")
}

fn with_margin() -> Orca {
    Orca::new(OrcaParams {
        margin: 0.01,
        ..Default::default()
    })
    .expect("valid")
}

fn head_on() -> Scenario {
    scenario(
        "head-on",
        vec![
            agent(0, [-20.0, 0.0], [20.0, 0.0], 0.5),
            agent(1, [20.0, 0.0], [-20.0, 0.0], 0.5),
        ],
    )
}

fn crossing() -> Scenario {
    scenario(
        "cross",
        vec![
            agent(0, [-20.0, 0.0], [20.0, 0.0], 0.5),
            agent(1, [20.0, 0.0], [-20.0, 0.0], 0.5),
            agent(2, [0.0, -20.0], [0.0, 20.0], 0.5),
            agent(3, [0.0, 20.0], [0.0, -20.0], 0.5),
        ],
    )
}

#[test]
fn head_on_pair_passes_without_collision() {
    let r = run_with(head_on(), with_margin(), Box::new(NoNegotiation), 0);
    assert_clean(&r);
    let m = &r.metrics;
    // The margin is kept (to rounding), and the detour is small: 39.75 m
    // at 2 m/s is 19.9 s.
    assert!(m.min_distance.expect("two agents") > 0.01 - 1e-9, "{m:?}");
    assert!(m.makespan.expect("all arrived") < 20.5, "{m:?}");
}

#[test]
fn four_agents_crossing_from_the_four_sides_pass_without_collision() {
    let r = run_with(crossing(), with_margin(), Box::new(NoNegotiation), 0);
    assert_clean(&r);
    assert!(r.metrics.min_distance.expect("agents") > 0.0);
}

#[test]
fn exact_orca_grazes_at_the_combined_radius() {
    // Margin 0 (RVO2): the closest approach of a head-on pair is r_i + r_j
    // up to rounding, in continuous time.
    let m = run(head_on()).metrics;
    assert_eq!(m.arrived, 2);
    let d = m.min_distance.expect("two agents");
    assert!(d.abs() < 1e-9, "{d}");
    // In the perfectly symmetric four-way crossing the agents touch at a
    // sample; RVO2's collision case (cut-off at 1 / dt) then only restores
    // the distance at the end of the step, and the straight motion in
    // between dips a few millimetres inside (a chord of the disc).
    let m = run(crossing()).metrics;
    assert_eq!(m.arrived, 4);
    let d = m.min_distance.expect("agents");
    assert!((-0.005..0.0).contains(&d), "{d}");
}

/// RVO2's `Circle` example: agent radius 1.5, maximum speed 2, neighbour
/// distance 15, 10 neighbours, horizons 10 s, dt 0.25 s; `n` agents evenly
/// on a circle of radius `radius` bound for the antipodes (RVO2: 250
/// agents, radius 200, preferred speed 1).
fn rvo2_circle(n: usize, radius: f64) -> Scenario {
    let mut s = Preset::Circle.build(n);
    for a in &mut s.agents {
        let dir = a.start.normalize();
        a.start = dir * radius;
        a.goal = -dir * radius;
        a.radius = 1.5;
        a.max_speed = 2.0;
    }
    s.sim.dt = 0.25;
    s.sim.sensing_range = 15.0;
    s.priorities.redraw_at = None;
    s.sim.time_limit = 5.0 * radius;
    s
}

#[test]
fn rvo2_circle_example_every_agent_arrives_with_bounded_overlap() {
    // 100 agents 4 m apart (radius 64) at full speed. ORCA is not
    // collision-free here, and neither is RVO2: once the crowd meets at the
    // centre the half-planes leave no velocity in about a quarter of the
    // agent-steps, and linearProgram3's least-violating velocity lets
    // agents overlap. RVO2 itself (C++, commit 1c25b27, float or double)
    // overlaps by up to 0.69 m in this setting and by 0.77 to 0.91 m in
    // its own 250-agent example, sampled at the steps.
    let s = rvo2_circle(100, 64.0);
    let r = run_with(s, rvo2(), Box::new(NoNegotiation), 0);
    let m = &r.metrics;
    assert_eq!(m.arrived, 100, "{m:?}");
    assert_eq!(m.invalid_commands, 0);
    // Straight-line travel is 64 s; the jam at the centre costs the rest.
    assert!(m.makespan.expect("all arrived") < 200.0, "{m:?}");
    // Overlaps stay well short of passing through: less than a third of
    // the combined radius 3 m.
    let d = m.min_distance.expect("agents");
    assert!(d > -1.0, "{m:?}");
}

#[test]
fn rvo2_circle_example_with_250_agents_every_agent_arrives() {
    // RVO2's own example: 250 agents 5 m apart on a circle of radius 200,
    // preferred speed 1 m/s. RVO2 overlaps by up to 0.91 m (float) or
    // 0.77 m (double) here, sampled at the steps.
    let s = rvo2_circle(250, 200.0);
    let orca = Orca::new(OrcaParams {
        pref_speed: Some(1.0),
        margin: 0.0,
        detour_obstacles: false,
        ..Default::default()
    })
    .expect("valid");
    let m = run_with(s, orca, Box::new(NoNegotiation), 0).metrics;
    assert_eq!(m.arrived, 250, "{m:?}");
    assert_eq!(m.invalid_commands, 0);
    // 400 m at 1 m/s; RVO2 (double) takes 809 s to bring every agent
    // within its radius of the goal.
    assert!(m.makespan.expect("all arrived") < 900.0, "{m:?}");
    assert!(m.min_distance.expect("agents") > -1.0, "{m:?}");
}

#[test]
fn gap_is_passed_without_crossing_the_wall() {
    for seed in 0..4 {
        let m = run_with(Preset::Gap.build(8), rvo2(), Box::new(NoNegotiation), seed).metrics;
        assert_eq!(m.wall_crossings, 0, "seed {seed}: {m:?}");
        assert_eq!(m.arrived, 8, "seed {seed}: {m:?}");
    }
}

#[test]
fn circle_obstacle_is_never_entered_and_agents_pass_it() {
    // Agents whose straight paths cross the obstacle off-centre slide past
    // it; the obstacle is a 16-gon round the circle, so it is not entered.
    let mut s = scenario(
        "obstacle",
        vec![
            agent(0, [-20.0, 1.0], [20.0, 1.0], 0.5),
            agent(1, [20.0, -1.5], [-20.0, -1.5], 0.5),
            agent(2, [-1.0, -20.0], [-1.0, 20.0], 0.5),
        ],
    );
    s.obstacles.push(Obstacle {
        center: Vec2::ZERO,
        radius: 5.0,
    });
    let r = run_with(s, with_margin(), Box::new(NoNegotiation), 0);
    assert_clean(&r);
    assert_eq!(r.metrics.obstacle_collisions, 0);
}

#[test]
fn a_crowd_aimed_at_an_obstacle_never_enters_it() {
    // The `obstacle` preset aims every agent straight through the centre:
    // ORCA leaves no tangential preferred motion and the crowd stands
    // still against the obstacle (a known ORCA local minimum), but nobody
    // enters it.
    let mut s = Preset::Obstacle.build(8);
    for a in &mut s.agents {
        a.radius = 0.5;
    }
    s.sim.sensing_range = 15.0;
    s.sim.time_limit = 100.0;
    let m = run(s).metrics;
    assert_eq!(m.obstacle_collisions, 0, "{m:?}");
    assert_eq!(m.invalid_commands, 0);
}

#[test]
fn priority_shares_make_the_higher_priority_agent_deviate_less() {
    let make = || {
        let mut s = scenario(
            "head-on",
            vec![
                // Off the common line by 0.1 m, point-symmetric: exactly
                // collinear, ORCA with a short horizon projects on the
                // cut-off circle, straight back, and the pair stalls.
                agent(0, [-20.0, 0.05], [20.0, 0.05], 0.5),
                agent(1, [20.0, -0.05], [-20.0, -0.05], 0.5),
            ],
        );
        s.agents[0].priority = Some(5.0);
        s.agents[1].priority = Some(1.5);
        s
    };
    // With RVO2's 10 s horizon the pair has already dodged when the
    // conflict (4 s horizon) starts the dialogue, and nothing is left to
    // share; a 2 s horizon lets the agreement come first.
    let orca = || {
        Orca::new(OrcaParams {
            time_horizon: 2.0,
            margin: 0.01,
            ..Default::default()
        })
        .expect("valid")
    };
    let deviation = |neg: Box<dyn Negotiator>| {
        let mut sim = Simulation::new(make(), orca(), neg, 0).expect("valid");
        let mut dev = [0.0f64; 2];
        while !sim.is_done() {
            sim.step();
            for (d, a) in dev.iter_mut().zip(sim.agents()) {
                *d = d.max(a.pos.y.abs());
            }
        }
        let r = sim.finish();
        assert_clean(&r);
        (dev, r.metrics.agreements)
    };
    let (equal, _) = deviation(Box::new(NoNegotiation));
    assert!((equal[0] - equal[1]).abs() < 1e-9, "{equal:?}");
    let (ruled, agreements) = deviation(Box::new(RuleNegotiator));
    assert_eq!(agreements, 1);
    // Shares 1.5/6.5 and 5/6.5 of the 1.01 m the pair needs.
    assert!(ruled[0] < 0.5 * ruled[1], "{ruled:?}");
    assert!((ruled[0] + ruled[1] - 1.01).abs() < 0.02, "{ruled:?}");
}

#[test]
fn coincident_agents_and_an_agent_at_its_goal_give_no_nan() {
    let s = scenario(
        "degenerate",
        vec![
            agent(0, [0.0, 0.0], [10.0, 0.0], 0.5),
            agent(1, [0.0, 0.0], [-10.0, 0.0], 0.5),
            agent(2, [5.0, 5.0], [5.0, 5.0], 0.5),
            agent(3, [0.0, 0.0], [0.0, 10.0], 0.5),
        ],
    );
    let mut sim = Simulation::new_unchecked(s, rvo2(), Box::new(NoNegotiation), 0);
    while !sim.is_done() {
        sim.step();
        for a in sim.agents() {
            assert!(a.pos.is_finite() && a.vel.is_finite(), "{a:?}");
        }
    }
    let r = sim.finish();
    assert_eq!(r.metrics.invalid_commands, 0);
    assert!(r.metrics.arrived == 4, "{:?}", r.metrics);
}

#[test]
fn same_seed_gives_identical_json_whatever_the_thread_count() {
    let once = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool");
        pool.install(|| {
            let mut s = rvo2_circle(600, 480.0);
            s.sim.time_limit = 20.0;
            let r = run_with(s, rvo2(), Box::new(NoNegotiation), 7);
            serde_json::to_string(&r).expect("serialisable")
        })
    };
    assert_eq!(once(1), once(2));
}

/// The README numbers: presets `free`, `obstacle` and `gap` with 8 point
/// agents over seeds 0..20, no negotiation, default scenarios; ORCA with
/// its defaults (margin 0, RVO2) and with a 0.15 m margin. Run with
/// `cargo test -p faca-planners --test orca -- --ignored --nocapture`.
#[test]
#[ignore = "a report, not a check"]
fn preset_report() {
    println!(
        "| preset | margin | success | arrived | collisions | obstacle | wall | TTG (s) | makespan (s) | MMD (m) | min dist (m) |"
    );
    println!("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    for margin in [0.0, 0.15] {
        for preset in [Preset::Free, Preset::Obstacle, Preset::Gap] {
            let n = 8;
            let runs: Vec<_> = (0..20u64)
                .into_par_iter()
                .map(|seed| {
                    let orca = Orca::new(OrcaParams {
                        margin,
                        ..Default::default()
                    })
                    .expect("valid");
                    run_with(preset.build(n), orca, Box::new(NoNegotiation), seed)
                })
                .collect();
            let mean = |v: Vec<f64>| {
                if v.is_empty() {
                    "-".to_string()
                } else {
                    format!(
                        "{:.2} ({})",
                        v.iter().sum::<f64>() / v.len() as f64,
                        v.len()
                    )
                }
            };
            let sum = |f: &dyn Fn(&RunResult) -> usize| runs.iter().map(f).sum::<usize>();
            let min = runs
                .iter()
                .filter_map(|r| r.metrics.min_distance)
                .fold(f64::INFINITY, f64::min);
            println!(
                "| {preset} | {margin} | {}/20 | {}/{} | {} | {} | {} | {} | {} | {} | {min:.3} |",
                sum(&|r| usize::from(r.metrics.success)),
                sum(&|r| r.metrics.arrived),
                20 * n,
                sum(&|r| r.metrics.collisions),
                sum(&|r| r.metrics.obstacle_collisions),
                sum(&|r| r.metrics.wall_crossings),
                mean(runs.iter().filter_map(|r| r.metrics.ttg_mean).collect()),
                mean(runs.iter().filter_map(|r| r.metrics.makespan).collect()),
                mean(runs.iter().filter_map(|r| r.metrics.mmd).collect()),
            );
        }
    }
}
