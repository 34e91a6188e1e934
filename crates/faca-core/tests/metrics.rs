//! The metrics on hand-built runs whose answers are known, with a planner
//! that drives straight at its goal and never avoids anything.

use faca_core::geometry::Vec2;
use faca_core::negotiation::{Negotiator, Reply, Turn};
use faca_core::planner::{AgentView, Command, Planner};
use faca_core::result::RunResult;
use faca_core::scenario::{AgentSpec, Origin, PrioritySchedule, Scenario};
use faca_core::sim::Simulation;
use faca_core::world::{Gap, Obstacle, Wall};

/// Straight to the goal at full speed, without overshooting.
struct Straight;

impl Planner for Straight {
    type Memory = ();
    fn name(&self) -> &str {
        "straight"
    }
    fn plan(&self, v: &AgentView<'_>, _: &mut ()) -> Command {
        let to = v.agent.goal - v.agent.pos;
        let speed = v.agent.max_speed.min(to.length() / v.dt);
        (to.normalize_or_zero() * speed).into()
    }
}

struct Silent;

impl Negotiator for Silent {
    fn name(&self) -> &str {
        "none"
    }
    fn negotiates(&self) -> bool {
        false
    }
    fn reply(&self, _: &Turn<'_>) -> Reply {
        Reply::default()
    }
}

fn agent(id: u32, start: [f64; 2], goal: [f64; 2], speed: f64, priority: f64) -> AgentSpec {
    AgentSpec {
        id,
        role: "robot".into(),
        mission: String::new(),
        start: Vec2::from(start),
        goal: Vec2::from(goal),
        max_speed: speed,
        radius: 0.0,
        priority: Some(priority),
    }
}

fn world(agents: Vec<AgentSpec>) -> Scenario {
    let mut s: Scenario = toml::from_str("name = \"t\"\nagents = []").expect("minimal");
    s.agents = agents;
    s.priorities = PrioritySchedule::default();
    s.sim.time_limit = 60.0;
    s.origin = Origin::Code;
    s
}

fn run(s: Scenario) -> RunResult {
    Simulation::new(s, Straight, Box::new(Silent), 0)
        .expect("valid")
        .run()
}

fn assert_close(x: Option<f64>, want: f64) {
    let x = x.expect("defined");
    assert!((x - want).abs() < 1e-9, "{x} != {want}");
}

#[test]
fn a_head_on_collision_is_counted_and_fails_the_run() {
    let r = run(world(vec![
        agent(0, [-10.0, 0.0], [10.0, 0.0], 2.0, 3.0),
        agent(1, [10.0, 0.0], [-10.0, 0.0], 2.0, 3.0),
    ]));
    assert_eq!(r.metrics.collisions, 1);
    assert!(!r.metrics.success);
    assert_eq!(
        r.metrics.arrived, 2,
        "straight robots pass through each other"
    );
    assert!(r.metrics.min_distance.is_some_and(|d| d < 1e-9));
    assert_eq!(r.safety_events.len(), 1);
    assert_eq!(r.safety_events[0].kind, "collision");
}

#[test]
fn robots_cannot_tunnel_through_each_other_between_steps() {
    // 10 m/s toward each other, 0.05 m apart sideways: with dt = 0.05 they
    // jump 1 m per step, so no sampled state is within 0.1 m, but the
    // motion is.
    let mut s = world(vec![
        agent(0, [-10.25, 0.0], [9.75, 0.0], 10.0, 3.0),
        agent(1, [10.0, 0.05], [-10.0, 0.05], 10.0, 3.0),
    ]);
    s.sim.time_limit = 5.0;
    let r = run(s);
    assert_eq!(r.metrics.collisions, 1, "{:?}", r.metrics);
    let d = r.metrics.min_distance.expect("two robots");
    assert!((d - 0.05).abs() < 1e-9, "min distance {d}");
}

#[test]
fn mmd_of_two_parallel_robots_is_their_spacing() {
    let r = run(world(vec![
        agent(0, [0.0, 0.0], [20.0, 0.0], 2.0, 3.0),
        agent(1, [0.0, 3.0], [20.0, 3.0], 2.0, 3.0),
    ]));
    assert!(r.metrics.success);
    assert!((r.metrics.mmd.expect("mmd") - 3.0).abs() < 1e-9);
    // 19.75 m (goal minus tolerance) at 0.1 m per step: 198 steps.
    assert_close(r.metrics.ttg_mean, 9.9);
    assert_close(r.metrics.makespan, 9.9);
}

#[test]
fn walls_obstacles_and_gaps_are_accounted() {
    let mut s = world(vec![
        // Through the gap.
        agent(0, [-5.0, 0.0], [5.0, 0.0], 2.0, 3.0),
        // Through solid wall.
        agent(1, [-5.0, 5.0], [5.0, 5.0], 2.0, 3.0),
        // Through the obstacle.
        agent(2, [-5.0, -8.0], [15.0, -8.0], 2.0, 3.0),
    ]);
    s.walls.push(Wall {
        from: Vec2::new(0.0, -6.0),
        to: Vec2::new(0.0, 6.0),
        gaps: vec![Gap {
            center: Vec2::ZERO,
            width: 0.5,
        }],
    });
    s.obstacles.push(Obstacle {
        center: Vec2::new(5.0, -8.5),
        radius: 1.0,
    });
    let r = run(s);
    assert_eq!(r.agents[0].gap_passages, 1);
    assert_eq!(r.agents[0].wall_crossings, 0);
    assert_eq!(r.agents[1].wall_crossings, 1);
    assert_eq!(r.metrics.wall_crossings, 1);
    assert_eq!(r.metrics.obstacle_collisions, 1);
    assert!(!r.metrics.success);
    // All arrived, so the flow rate is defined: N / (z T); the longest
    // path is 20 m, reached within tolerance after 198 steps.
    assert_close(r.metrics.makespan, 9.9);
    assert_close(r.metrics.flow_rate, 3.0 / (0.5 * 9.9));
}

#[test]
fn priority_order_kendall_tau_and_fairness_on_known_arrivals() {
    // Side by side (1 m apart, same velocity: in conflict from the start);
    // the higher-priority robot has the longer way, so it arrives last.
    let r = run(world(vec![
        agent(0, [0.0, 0.0], [20.0, 0.0], 2.0, 5.0),
        agent(1, [0.0, 1.0], [10.0, 1.0], 2.0, 1.0),
    ]));
    assert!(r.metrics.success);
    assert!(!r.metrics.priority_order_match);
    assert_eq!(r.metrics.kendall_tau, Some(-1.0));
    assert_eq!(r.metrics.fairness_violations, 1);
    // Swap the priorities: now the order is right.
    let r = run(world(vec![
        agent(0, [0.0, 0.0], [20.0, 0.0], 2.0, 1.0),
        agent(1, [0.0, 1.0], [10.0, 1.0], 2.0, 5.0),
    ]));
    assert!(r.metrics.priority_order_match);
    assert_eq!(r.metrics.kendall_tau, Some(1.0));
    assert_eq!(r.metrics.fairness_violations, 0);
}

#[test]
fn a_robot_that_never_arrives_makes_ttg_null() {
    let mut s = world(vec![
        agent(0, [0.0, 0.0], [4.0, 0.0], 2.0, 3.0),
        agent(1, [0.0, 5.0], [100.0, 5.0], 2.0, 3.0),
    ]);
    s.sim.time_limit = 10.0;
    let r = run(s);
    assert_eq!(r.metrics.arrived, 1);
    assert!(!r.metrics.success);
    assert_eq!(r.metrics.ttg_mean, None);
    assert_eq!(r.metrics.makespan, None);
    // 3.75 m at 0.1 m per step: 38 steps.
    assert_close(r.agents[0].arrival_time, 1.9);
    assert_eq!(r.agent_steps, 38 + 200);
}
