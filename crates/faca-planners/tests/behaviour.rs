//! Behaviour of FACA in the simulator: the properties the paper claims and
//! the project promises, each checked on whole runs.

use faca_core::geometry::Vec2;
use faca_core::negotiation::Negotiator;
use faca_core::presets::Preset;
use faca_core::result::RunResult;
use faca_core::scenario::{AgentSpec, Scenario};
use faca_core::sim::Simulation;
use faca_negotiation::{NoNegotiation, RuleNegotiator};
use faca_planners::Faca;
use rayon::prelude::*;

mod common;
use common::scenario;

/// A robot with the given priority (`None`: drawn from the seed).
fn agent(id: u32, start: [f64; 2], goal: [f64; 2], priority: Option<f64>) -> AgentSpec {
    AgentSpec {
        priority,
        ..common::agent(id, start, goal)
    }
}

fn negotiator(rule: bool) -> Box<dyn Negotiator> {
    if rule {
        Box::new(RuleNegotiator)
    } else {
        Box::new(NoNegotiation)
    }
}

fn run(s: Scenario, rule: bool, seed: u64) -> RunResult {
    Simulation::new(s, Faca::default(), negotiator(rule), seed)
        .expect("valid scenario")
        .run()
}

/// Steps a run and returns every agent's positions over time.
fn trajectories(s: Scenario, rule: bool, seed: u64) -> (Vec<Vec<Vec2>>, RunResult) {
    let mut sim = Simulation::new(s, Faca::default(), negotiator(rule), seed).expect("valid");
    let mut paths: Vec<Vec<Vec2>> = sim.agents().iter().map(|a| vec![a.pos]).collect();
    while !sim.is_done() {
        sim.step();
        for (p, a) in paths.iter_mut().zip(sim.agents()) {
            p.push(a.pos);
        }
    }
    (paths, sim.finish())
}

#[test]
fn head_on_pair_passes_each_dodging_to_its_left() {
    let s = scenario(
        "head-on",
        vec![
            agent(0, [-20.0, 0.0], [20.0, 0.0], Some(3.0)),
            agent(1, [20.0, 0.0], [-20.0, 0.0], Some(3.0)),
        ],
    );
    let (paths, r) = trajectories(s, false, 0);
    assert!(r.metrics.success, "{:?}", r.metrics);
    assert_eq!(r.metrics.collisions, 0);
    // xi turns the repulsion clockwise from the line between them: each
    // robot dodges to its own left, agent 0 (heading +x) to +y.
    let max_y0 = paths[0].iter().map(|p| p.y).fold(f64::MIN, f64::max);
    let min_y1 = paths[1].iter().map(|p| p.y).fold(f64::MAX, f64::min);
    assert!(max_y0 > 0.5 && min_y1 < -0.5, "{max_y0} {min_y1}");
    assert!(paths[0].iter().all(|p| p.y > -1e-9) && paths[1].iter().all(|p| p.y < 1e-9));
}

#[test]
fn three_robots_meeting_at_unequal_angles_circulate_the_same_way() {
    // Bearings 0, 100 and 230 degrees on a 20 m circle, bound for the
    // antipodes: no symmetry forces a common sense of rotation.
    let at = |deg: f64| {
        let b = deg.to_radians();
        [20.0 * b.cos(), 20.0 * b.sin()]
    };
    let s = scenario(
        "three",
        vec![
            agent(0, at(0.0), at(180.0), Some(3.0)),
            agent(1, at(100.0), at(280.0), Some(3.0)),
            agent(2, at(230.0), at(50.0), Some(3.0)),
        ],
    );
    let (paths, r) = trajectories(s, false, 0);
    assert!(r.metrics.success, "{:?}", r.metrics);
    // Angular momentum of each robot about the trio's centroid while they
    // are all within 4 m of it.
    let mut senses = Vec::new();
    for k in 1..paths[0].len() {
        let c = (paths[0][k] + paths[1][k] + paths[2][k]) / 3.0;
        if paths.iter().any(|p| (p[k] - c).length() > 4.0) {
            continue;
        }
        for p in &paths {
            let l = (p[k] - c).perp_dot(p[k] - p[k - 1]);
            if l.abs() > 1e-6 {
                senses.push(l.signum());
            }
        }
    }
    assert!(senses.len() > 10, "the robots never met: {}", senses.len());
    let clockwise = senses.iter().filter(|&&x| x < 0.0).count();
    assert_eq!(clockwise, senses.len(), "not all clockwise: {senses:?}");
}

/// Largest distance from the straight start-goal line, per agent.
fn deviations(paths: &[Vec<Vec2>]) -> Vec<f64> {
    paths
        .iter()
        .map(|p| {
            let (a, b) = (p[0], *p.last().expect("non-empty"));
            let dir = (b - a).normalize();
            p.iter()
                .map(|q| dir.perp_dot(*q - a).abs())
                .fold(0.0, f64::max)
        })
        .collect()
}

#[test]
fn higher_priority_deviates_less_in_a_symmetric_encounter() {
    let make = || {
        scenario(
            "head-on",
            vec![
                agent(0, [-20.0, 0.0], [20.0, 0.0], Some(5.0)),
                agent(1, [20.0, 0.0], [-20.0, 0.0], Some(1.5)),
            ],
        )
    };
    let (paths, r) = trajectories(make(), true, 0);
    assert!(r.metrics.success);
    assert_eq!(r.metrics.agreements, 1, "{:?}", r.dialogues);
    let d = deviations(&paths);
    // Measured: 0.66 m against 0.90 m.
    assert!(d[0] < 0.85 * d[1], "high {} vs low {}", d[0], d[1]);
    // Without negotiation the encounter is symmetric.
    let (paths, _) = trajectories(make(), false, 0);
    let d = deviations(&paths);
    assert!((d[0] - d[1]).abs() < 1e-9, "{d:?}");
}

#[test]
fn every_preset_succeeds_over_20_seeds_with_4_and_8_agents() {
    let cases: Vec<(Preset, usize, bool, u64)> = Preset::ALL
        .into_iter()
        .flat_map(|p| [4, 8].map(move |n| (p, n)))
        .flat_map(|(p, n)| [true, false].map(move |rule| (p, n, rule)))
        // Without negotiation the seed only changes priorities nobody
        // learns, so one seed stands for all.
        .flat_map(|(p, n, rule)| (0..if rule { 20 } else { 1 }).map(move |seed| (p, n, rule, seed)))
        .collect();
    let failures: Vec<String> = cases
        .par_iter()
        .filter_map(|&(p, n, rule, seed)| {
            let m = run(p.build(n), rule, seed).metrics;
            (!m.success || m.arrived != n || m.collisions > 0).then(|| {
                format!(
                    "{p} n={n} rule={rule} seed={seed}: arrived {}/{n}, collisions {}, obstacle {}, wall {}",
                    m.arrived, m.collisions, m.obstacle_collisions, m.wall_crossings
                )
            })
        })
        .collect();
    assert!(
        failures.is_empty(),
        "{} failures:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

#[test]
fn gap_is_crossed_through_the_gap_never_through_the_wall() {
    for seed in 0..10 {
        let s = Preset::Gap.build(8);
        let half = s.walls[0].gaps[0].width / 2.0;
        let (paths, r) = trajectories(s, true, seed);
        assert_eq!(r.metrics.wall_crossings, 0, "seed {seed}");
        for (i, p) in paths.iter().enumerate() {
            let mut crossed = 0;
            for w in p.windows(2) {
                let (a, b) = (w[0], w[1]);
                if (a.x < 0.0) != (b.x < 0.0) {
                    let t = a.x / (a.x - b.x);
                    let y = a.y + (b.y - a.y) * t;
                    assert!(
                        y.abs() <= half,
                        "seed {seed} agent {i} crossed x = 0 at y = {y}"
                    );
                    crossed += 1;
                }
            }
            assert!(crossed >= 1, "seed {seed} agent {i} never crossed");
            assert_eq!(r.agents[i].gap_passages as usize, crossed);
        }
    }
}

/// Two robots on crossing paths meet at the centre at t = 15 s. They first
/// negotiate at about t = 11.5 s; all priorities are drawn anew at t = 12 s.
fn crossing() -> Scenario {
    let mut s = scenario(
        "crossing",
        vec![
            agent(0, [-30.0, 0.0], [30.0, 0.0], None),
            agent(1, [0.0, -30.0], [0.0, 30.0], None),
        ],
    );
    s.priorities.redraw_at = Some(12.0);
    s
}

#[test]
fn after_a_priority_change_rule_negotiation_orders_arrivals_by_final_priority() {
    let seeds = 0..40u64;
    let rule: Vec<RunResult> = seeds.clone().map(|s| run(crossing(), true, s)).collect();
    let none: Vec<RunResult> = seeds.map(|s| run(crossing(), false, s)).collect();
    let rate = |rs: &[RunResult]| {
        rs.iter().filter(|r| r.metrics.priority_order_match).count() as f64 / rs.len() as f64
    };
    for r in rule.iter().chain(&none) {
        assert!(r.metrics.success);
        assert!(
            !r.priority_changes.is_empty(),
            "the schedule changed priorities"
        );
    }
    // The change made earlier agreements stale; most pairs renegotiated.
    let renegotiated = rule
        .iter()
        .filter(|r| {
            r.dialogues
                .iter()
                .any(|d| d.reason == "priority changed since the last agreement")
        })
        .count();
    assert!(
        renegotiated * 2 > rule.len(),
        "{renegotiated} of {}",
        rule.len()
    );
    let (r_rate, n_rate) = (rate(&rule), rate(&none));
    assert!(
        r_rate > 0.75,
        "rule: arrival order followed final priorities in {r_rate}"
    );
    assert!(r_rate > n_rate, "rule {r_rate} vs none {n_rate}");
    // Without negotiation nobody learns the priorities: the arrival order
    // is the same whatever they are.
    let first = |r: &RunResult| r.agents[0].arrival_time < r.agents[1].arrival_time;
    assert!(none.iter().all(|r| first(r) == first(&none[0])));
}

#[test]
fn same_seed_gives_identical_json_whatever_the_thread_count() {
    // 300 robots on a 60 m circle meet at the centre at t = 30 s: more
    // robots than one planning chunk, and plenty of conflicts and dialogues.
    let crowd = || {
        let mut s = Preset::Circle.build(300);
        for a in &mut s.agents {
            a.start *= 60.0 / a.start.length();
            a.goal = -a.start;
        }
        s.sim.time_limit = 40.0;
        s
    };
    let once = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool");
        pool.install(|| run(crowd(), true, 7))
    };
    let a = once(1);
    assert!(a.metrics.negotiations > 100, "{}", a.metrics.negotiations);
    assert!(a.metrics.min_distance.is_some_and(|d| d < 1.0));
    let json = |r: &RunResult| serde_json::to_string(r).expect("serialisable");
    assert_eq!(json(&a), json(&once(2)));
    let gap = |seed| json(&run(Preset::Gap.build(8), true, seed));
    assert_eq!(gap(3), gap(3));
    assert_ne!(gap(3), gap(4), "the seed matters");
}

#[test]
fn coincident_agents_and_an_agent_at_its_goal_give_no_nan() {
    let s = scenario(
        "degenerate",
        vec![
            agent(0, [0.0, 0.0], [10.0, 0.0], Some(3.0)),
            agent(1, [0.0, 0.0], [-10.0, 0.0], Some(3.0)),
            agent(2, [5.0, 5.0], [5.0, 5.0], Some(3.0)),
            agent(3, [0.0, 0.0], [0.0, 10.0], Some(3.0)),
        ],
    );
    let mut sim = Simulation::new_unchecked(s, Faca::default(), Box::new(RuleNegotiator), 0);
    while !sim.is_done() {
        sim.step();
        for a in sim.agents() {
            assert!(a.pos.is_finite() && a.vel.is_finite(), "{a:?}");
        }
    }
    let r = sim.finish();
    assert_eq!(r.metrics.invalid_commands, 0);
    assert_eq!(r.agents[2].arrival_time, Some(0.0), "starts at its goal");
    // serde_json would print NaN as null: check the numbers themselves.
    for a in &r.agents {
        assert!(a.end.is_finite() && a.path_length.is_finite(), "{a:?}");
        assert!(a.min_distance.is_some_and(f64::is_finite), "{a:?}");
    }
    let m = &r.metrics;
    for x in [m.mmd, m.min_distance, m.ttg_mean, m.makespan, m.kendall_tau] {
        assert!(x.is_none_or(f64::is_finite), "{m:?}");
    }
    assert!(m.mmd.is_some());
}
