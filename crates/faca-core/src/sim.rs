//! The deterministic simulator: owns state, time, the priority schedule,
//! neighbour search, the negotiation protocol and the metrics; asks the
//! planner for each agent's velocity from a read-only snapshot.

use std::collections::HashMap;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use rayon::prelude::*;

use crate::geometry::{Segment, Vec2};
use crate::grid::Grid;
use crate::metrics::{Metrics, Recorder, kendall_tau, ordered, priority_order_match};
use crate::negotiation::{NegotiationHub, Negotiator, Outcome, Profile, ProfileSource};
use crate::planner::{AgentState, AgentView, Command, Neighbour, Planner, closest_approach};
use crate::result::{AgentResult, PriorityEvent, RunResult, SafetyEvent};
use crate::scenario::{Scenario, ScenarioError};
use crate::world::StaticWorld;

/// Agents are planned in chunks of this many, one scratch buffer per chunk.
const CHUNK: usize = 256;
use crate::params::TIME_EPS;

#[derive(Debug, Clone)]
enum EventKind {
    Redraw,
    Set { index: usize, priority: f64 },
}

#[derive(Debug, Clone)]
struct Event {
    t: f64,
    kind: EventKind,
}

#[derive(Debug, Clone)]
struct Info {
    role: String,
    mission: String,
    initial_priority: f64,
}

/// A running simulation of one scenario with one planner and negotiator.
pub struct Simulation<P: Planner> {
    scenario: Scenario,
    world: StaticWorld,
    planner: P,
    negotiator: Box<dyn Negotiator>,
    seed: u64,
    info: Vec<Info>,
    agents: Vec<AgentState>,
    positions: Vec<Vec2>,
    radii: Vec<f64>,
    ids: Vec<u32>,
    arrived_at: Vec<Option<f64>>,
    versions: Vec<u32>,
    path_length: Vec<f64>,
    gap_passages: Vec<u32>,
    wall_hits: Vec<u32>,
    memory: Vec<P::Memory>,
    commands: Vec<Command>,
    /// Positions after the step's motion (scratch for the safety check).
    new_positions: Vec<Vec2>,
    /// Whether each agent had arrived when the step began.
    arrived_before: Vec<bool>,
    /// The largest max speed of any agent (m/s).
    max_speed: f64,
    /// Agent-steps actually planned (active agents only).
    agent_steps: u64,
    timing: PhaseTiming,
    events: Vec<Event>,
    next_event: usize,
    priority_log: Vec<PriorityEvent>,
    rng: ChaCha8Rng,
    normal: Normal<f64>,
    step: u64,
    max_steps: u64,
    grid: Grid,
    hub: NegotiationHub,
    rec: Recorder,
}

struct Profiles<'a> {
    info: &'a [Info],
    agents: &'a [AgentState],
    versions: &'a [u32],
}

impl ProfileSource for Profiles<'_> {
    fn profile(&self, index: usize) -> Profile {
        let a = &self.agents[index];
        Profile {
            id: a.id,
            role: self.info[index].role.clone(),
            mission: self.info[index].mission.clone(),
            priority: a.priority,
            distance_to_goal: (a.goal - a.pos).length(),
        }
    }

    fn version(&self, index: usize) -> u32 {
        self.versions[index]
    }
}

impl<P: Planner> Simulation<P> {
    /// Validates the scenario and sets up a run with `seed`.
    pub fn new(
        scenario: Scenario,
        planner: P,
        negotiator: Box<dyn Negotiator>,
        seed: u64,
    ) -> Result<Self, ScenarioError> {
        scenario.validate()?;
        Ok(Self::new_unchecked(scenario, planner, negotiator, seed))
    }

    /// Sets up a run without validating the scenario: for tests and tools
    /// that build degenerate worlds on purpose (coincident agents, say).
    /// The simulator still never produces NaN, but metrics of an invalid
    /// world may be meaningless.
    pub fn new_unchecked(
        scenario: Scenario,
        mut planner: P,
        negotiator: Box<dyn Negotiator>,
        seed: u64,
    ) -> Self {
        let pr = &scenario.priorities;
        let normal = Normal::new(pr.mean, pr.std_dev.max(0.0))
            .unwrap_or_else(|_| Normal::new(3.0, 1.0).expect("constant parameters"));
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let min = pr.min;
        let mut info = Vec::with_capacity(scenario.agents.len());
        let mut agents = Vec::with_capacity(scenario.agents.len());
        for a in &scenario.agents {
            let priority = a
                .priority
                .unwrap_or_else(|| normal.sample(&mut rng).max(min));
            info.push(Info {
                role: a.role.clone(),
                mission: a.mission.clone(),
                initial_priority: priority,
            });
            agents.push(AgentState {
                id: a.id,
                pos: a.start,
                vel: Vec2::ZERO,
                goal: a.goal,
                radius: a.radius,
                max_speed: a.max_speed,
                priority,
            });
        }
        let index_of: HashMap<u32, usize> =
            agents.iter().enumerate().map(|(i, a)| (a.id, i)).collect();
        let mut events = Vec::new();
        if let Some(t) = pr.redraw_at {
            events.push(Event {
                t,
                kind: EventKind::Redraw,
            });
        }
        for c in &pr.changes {
            if let Some(&index) = index_of.get(&c.agent) {
                events.push(Event {
                    t: c.t,
                    kind: EventKind::Set {
                        index,
                        priority: c.priority,
                    },
                });
            }
        }
        // Stable: a redraw precedes explicit changes at the same time.
        events.sort_by(|a, b| a.t.total_cmp(&b.t));
        let n = agents.len();
        let radii: Vec<f64> = agents.iter().map(|a| a.radius).collect();
        let sim = &scenario.sim;
        let max_steps = (sim.time_limit / sim.dt - TIME_EPS).ceil().max(0.0) as u64;
        let world = StaticWorld::new(scenario.obstacles.clone(), scenario.walls.clone());
        planner.prepare(&world);
        let max_speed = agents.iter().map(|a| a.max_speed).fold(0.0, f64::max);
        let tol = sim.goal_tolerance;
        let arrived_at = agents
            .iter()
            .map(|a| ((a.goal - a.pos).length() <= tol).then_some(0.0))
            .collect();
        Self {
            rec: Recorder::new(&radii, sim.collision_distance),
            hub: NegotiationHub::new(scenario.negotiation.clone()),
            world,
            planner,
            negotiator,
            seed,
            info,
            positions: agents.iter().map(|a| a.pos).collect(),
            ids: agents.iter().map(|a| a.id).collect(),
            radii,
            agents,
            arrived_at,
            versions: vec![0; n],
            path_length: vec![0.0; n],
            gap_passages: vec![0; n],
            wall_hits: vec![0; n],
            memory: vec![P::Memory::default(); n],
            commands: vec![Command::default(); n],
            new_positions: vec![Vec2::ZERO; n],
            arrived_before: vec![false; n],
            max_speed,
            agent_steps: 0,
            timing: PhaseTiming::default(),
            events,
            next_event: 0,
            priority_log: Vec::new(),
            rng,
            normal,
            step: 0,
            max_steps,
            grid: Grid::new(),
            scenario,
        }
    }

    /// Simulated time now (s).
    pub fn time(&self) -> f64 {
        self.step as f64 * self.scenario.sim.dt
    }

    /// Steps taken so far.
    pub fn steps(&self) -> u64 {
        self.step
    }

    /// The agents' current states, in scenario order.
    pub fn agents(&self) -> &[AgentState] {
        &self.agents
    }

    /// Arrival time of each agent so far.
    pub fn arrivals(&self) -> &[Option<f64>] {
        &self.arrived_at
    }

    /// The static world.
    pub fn world(&self) -> &StaticWorld {
        &self.world
    }

    /// The scenario being run.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// True once every agent has arrived or the time limit is reached.
    pub fn is_done(&self) -> bool {
        self.step >= self.max_steps || self.arrived_at.iter().all(Option::is_some)
    }

    /// Runs to the end and returns the result.
    pub fn run(mut self) -> RunResult {
        while !self.is_done() {
            self.step();
        }
        self.finish()
    }

    /// Advances the world by one step `dt`.
    pub fn step(&mut self) {
        let t = self.time();
        let mut clock = PhaseClock::start();
        self.apply_schedule(t);
        let profiles = Profiles {
            info: &self.info,
            agents: &self.agents,
            versions: &self.versions,
        };
        self.hub.deliver(t, &*self.negotiator, &profiles);
        clock.lap(&mut self.timing.negotiation);

        self.index();
        clock.lap(&mut self.timing.neighbours);
        let leave = self.scenario.sim.arrived_agents_leave;
        let arrived = &self.arrived_at;
        self.rec
            .observe(&self.grid, &self.positions, &self.radii, |i| {
                !(leave && arrived[i].is_some())
            });
        clock.lap(&mut self.timing.metrics);

        let conflicts = self.plan(t);
        for &(i, j) in &conflicts {
            self.rec
                .conflict_pairs
                .insert(ordered(self.ids[i], self.ids[j]));
        }
        clock.lap(&mut self.timing.planning);
        let profiles = Profiles {
            info: &self.info,
            agents: &self.agents,
            versions: &self.versions,
        };
        self.hub.start(t, &conflicts, &*self.negotiator, &profiles);
        clock.lap(&mut self.timing.negotiation);

        self.integrate(t);
        clock.lap(&mut self.timing.integration);
        // Continuous-time safety check of the motion just made, against the
        // grid of the step's start positions (which still holds the agents
        // that arrived during the step).
        for (n, a) in self.new_positions.iter_mut().zip(&self.agents) {
            *n = a.pos;
        }
        let dt = self.scenario.sim.dt;
        self.rec.observe_motion(
            t + dt,
            &self.grid,
            &self.positions,
            &self.new_positions,
            &self.radii,
            &self.ids,
            self.max_speed * dt,
            |i| !(leave && self.arrived_before[i]),
        );
        clock.lap(&mut self.timing.metrics);
        self.step += 1;
    }

    /// Wall-clock time spent so far in each phase of the step. Kept out of
    /// the run's result, which must not depend on the machine.
    pub fn timing(&self) -> PhaseTiming {
        self.timing
    }

    fn index(&mut self) {
        for (p, a) in self.positions.iter_mut().zip(&self.agents) {
            *p = a.pos;
        }
        for (b, a) in self.arrived_before.iter_mut().zip(&self.arrived_at) {
            *b = a.is_some();
        }
        let leave = self.scenario.sim.arrived_agents_leave;
        let arrived = &self.arrived_at;
        self.grid.rebuild(
            &self.positions,
            |i| !(leave && arrived[i].is_some()),
            self.scenario.sim.sensing_range,
        );
    }

    fn apply_schedule(&mut self, t: f64) {
        while let Some(ev) = self.events.get(self.next_event) {
            if ev.t > t + TIME_EPS {
                break;
            }
            let ev = ev.clone();
            self.next_event += 1;
            match ev.kind {
                EventKind::Redraw => {
                    for i in 0..self.agents.len() {
                        let p = self
                            .normal
                            .sample(&mut self.rng)
                            .max(self.scenario.priorities.min);
                        self.set_priority(i, p, t, "redraw");
                    }
                }
                EventKind::Set { index, priority } => {
                    self.set_priority(index, priority, t, "explicit");
                }
            }
        }
    }

    fn set_priority(&mut self, i: usize, p: f64, t: f64, cause: &str) {
        let old = self.agents[i].priority;
        if old == p {
            return;
        }
        self.agents[i].priority = p;
        self.versions[i] += 1;
        self.priority_log.push(PriorityEvent {
            t,
            agent: self.agents[i].id,
            from: old,
            to: p,
            cause: cause.into(),
        });
    }

    /// Plans every active agent in parallel; returns the conflicting pairs
    /// `(i, j)`, `i < j`, of two active agents, sorted.
    fn plan(&mut self, t: f64) -> Vec<(usize, usize)> {
        let ctx = PlanContext {
            agents: &self.agents,
            positions: &self.positions,
            arrived: &self.arrived_at,
            grid: &self.grid,
            world: &self.world,
            scenario: &self.scenario,
            hub: &self.hub,
            beliefs: self.negotiator.negotiates() && self.hub.has_beliefs(),
            planner: &self.planner,
            time: t,
        };
        let per_chunk: Vec<Vec<(usize, usize)>> = self
            .commands
            .par_chunks_mut(CHUNK)
            .zip(self.memory.par_chunks_mut(CHUNK))
            .enumerate()
            .map(|(c, (cmds, mems))| {
                let mut scratch = Vec::new();
                let mut conflicts = Vec::new();
                for (k, (cmd, m)) in cmds.iter_mut().zip(mems).enumerate() {
                    *cmd = ctx.plan_one(c * CHUNK + k, m, &mut scratch, &mut conflicts);
                }
                conflicts
            })
            .collect();
        let mut all: Vec<(usize, usize)> = per_chunk.into_iter().flatten().collect();
        all.sort_unstable();
        all
    }

    fn integrate(&mut self, t: f64) {
        let dt = self.scenario.sim.dt;
        let tol = self.scenario.sim.goal_tolerance;
        let check_walls = !self.world.walls().is_empty();
        for i in 0..self.agents.len() {
            if self.arrived_at[i].is_some() {
                continue;
            }
            self.agent_steps += 1;
            let cmd = self.commands[i];
            if cmd.fallback {
                self.rec.planner_fallbacks += 1;
            }
            let mut v = cmd.velocity;
            if !v.is_finite() {
                v = Vec2::ZERO;
                self.rec.invalid_commands += 1;
            }
            let a = &mut self.agents[i];
            let speed = v.length();
            if speed > a.max_speed {
                v *= a.max_speed / speed;
            }
            let old = a.pos;
            let new = old + v * dt;
            if check_walls && let Some(c) = self.world.wall_crossing(old, new) {
                if c.through_gap {
                    self.gap_passages[i] += 1;
                } else {
                    self.wall_hits[i] += 1;
                    self.rec.wall_crossings += 1;
                    self.rec.events.push(SafetyEvent {
                        t: t + dt,
                        kind: "wall".into(),
                        agents: vec![a.id],
                        at: c.point,
                    });
                }
            }
            let motion = Segment::new(old, new);
            for (k, o) in self.world.obstacles().iter().enumerate() {
                if motion.distance(o.center) < o.radius + a.radius - TIME_EPS
                    && self.rec.obstacle_hits.insert((a.id, k as u32))
                {
                    self.rec.events.push(SafetyEvent {
                        t: t + dt,
                        kind: "obstacle".into(),
                        agents: vec![a.id],
                        at: new,
                    });
                }
            }
            a.pos = new;
            a.vel = v;
            self.path_length[i] += (new - old).length();
            if (new - a.goal).length() <= tol {
                a.vel = Vec2::ZERO;
                self.arrived_at[i] = Some((self.step + 1) as f64 * dt);
            }
        }
    }

    /// Ends the run (wherever it is) and computes the result.
    pub fn finish(mut self) -> RunResult {
        let t = self.time();
        self.index();
        let leave = self.scenario.sim.arrived_agents_leave;
        let arrived = &self.arrived_at;
        self.rec
            .observe(&self.grid, &self.positions, &self.radii, |i| {
                !(leave && arrived[i].is_some())
            });
        let metrics = self.metrics();
        let agents = (0..self.agents.len())
            .map(|i| AgentResult {
                id: self.agents[i].id,
                role: self.info[i].role.clone(),
                mission: self.info[i].mission.clone(),
                start: self.scenario.agents[i].start,
                goal: self.agents[i].goal,
                end: self.agents[i].pos,
                initial_priority: self.info[i].initial_priority,
                final_priority: self.agents[i].priority,
                arrived: self.arrived_at[i].is_some(),
                arrival_time: self.arrived_at[i],
                path_length: self.path_length[i],
                min_distance: self.rec.min_dist[i]
                    .is_finite()
                    .then_some(self.rec.min_dist[i]),
                gap_passages: self.gap_passages[i],
                wall_crossings: self.wall_hits[i],
            })
            .collect();
        let mut safety_events = std::mem::take(&mut self.rec.events);
        safety_events.sort_by(|a, b| a.t.total_cmp(&b.t));
        RunResult {
            planner: self.planner.name().to_string(),
            planner_params: self.planner.params(),
            negotiator: self.negotiator.name().to_string(),
            seed: self.seed,
            steps: self.step,
            agent_steps: self.agent_steps,
            sim_time: t,
            metrics,
            agents,
            priority_changes: self.priority_log,
            safety_events,
            dialogues: self.hub.into_dialogues(),
            scenario: self.scenario,
        }
    }

    fn metrics(&self) -> Metrics {
        let n = self.agents.len();
        let ttg: Vec<Option<f64>> = self.arrived_at.clone();
        let arrived = ttg.iter().flatten().count();
        let all = arrived == n;
        let ttg_mean = all.then(|| ttg.iter().flatten().sum::<f64>() / n as f64);
        let makespan = all.then(|| ttg.iter().flatten().copied().fold(0.0, f64::max));
        let finite: Vec<f64> = self
            .rec
            .min_dist
            .iter()
            .copied()
            .filter(|d| d.is_finite())
            .collect();
        let mmd = (!finite.is_empty()).then(|| finite.iter().sum::<f64>() / finite.len() as f64);
        let min_distance = finite.iter().copied().reduce(f64::min);
        let z = self.world.total_gap_width();
        let flow_rate = match makespan {
            Some(t) if self.world.has_gaps() && t > 0.0 => Some(n as f64 / (z * t)),
            _ => None,
        };
        let prio: Vec<f64> = self.agents.iter().map(|a| a.priority).collect();
        let later = |a: Option<f64>, b: Option<f64>| match (a, b) {
            (Some(x), Some(y)) => x > y,
            (None, Some(_)) => true,
            _ => false,
        };
        let (at, ap): (Vec<f64>, Vec<f64>) =
            (0..n).filter_map(|i| ttg[i].map(|t| (t, prio[i]))).unzip();
        let index_of: HashMap<u32, usize> = self
            .ids
            .iter()
            .enumerate()
            .map(|(i, &id)| (id, i))
            .collect();
        let fairness_violations = self
            .rec
            .conflict_pairs
            .iter()
            .filter(|(a, b)| {
                let (i, j) = (index_of[a], index_of[b]);
                (prio[i] > prio[j] && later(ttg[i], ttg[j]))
                    || (prio[j] > prio[i] && later(ttg[j], ttg[i]))
            })
            .count();
        let dialogues = self.hub.dialogues();
        let collisions = self.rec.collisions.len();
        let obstacle_collisions = self.rec.obstacle_hits.len();
        let wall_crossings = self.rec.wall_crossings;
        Metrics {
            agents: n,
            arrived,
            success: all && collisions == 0 && obstacle_collisions == 0 && wall_crossings == 0,
            ttg_mean,
            makespan,
            mmd,
            min_distance,
            collisions,
            obstacle_collisions,
            wall_crossings,
            flow_rate,
            priority_order_match: priority_order_match(&ttg, &prio),
            kendall_tau: kendall_tau(&at, &ap),
            fairness_violations,
            negotiations: dialogues.len(),
            agreements: dialogues
                .iter()
                .filter(|d| matches!(d.outcome, Outcome::Agreed { .. }))
                .count(),
            messages: dialogues.iter().map(|d| d.messages.len()).sum(),
            invalid_commands: self.rec.invalid_commands,
            planner_fallbacks: self.rec.planner_fallbacks,
        }
    }
}

/// Wall-clock seconds spent in each phase of [`Simulation::step`].
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct PhaseTiming {
    /// Rebuilding the neighbour grid.
    pub neighbours: f64,
    /// The priority schedule and the negotiation protocol (delivering
    /// messages, opening dialogues).
    pub negotiation: f64,
    /// Gathering each agent's view and running the planner (parallel).
    pub planning: f64,
    /// Moving the agents, arrivals, wall and obstacle checks.
    pub integration: f64,
    /// Distances, collisions (continuous-time) and conflict bookkeeping.
    pub metrics: f64,
}

impl PhaseTiming {
    /// The sum of all phases (s).
    pub fn total(&self) -> f64 {
        self.neighbours + self.negotiation + self.planning + self.integration + self.metrics
    }
}

struct PhaseClock(std::time::Instant);

impl PhaseClock {
    fn start() -> Self {
        Self(std::time::Instant::now())
    }

    fn lap(&mut self, into: &mut f64) {
        let now = std::time::Instant::now();
        *into += (now - self.0).as_secs_f64();
        self.0 = now;
    }
}

/// The read-only snapshot planners see during one step.
struct PlanContext<'a, P: Planner> {
    agents: &'a [AgentState],
    positions: &'a [Vec2],
    arrived: &'a [Option<f64>],
    grid: &'a Grid,
    world: &'a StaticWorld,
    scenario: &'a Scenario,
    hub: &'a NegotiationHub,
    beliefs: bool,
    planner: &'a P,
    time: f64,
}

impl<P: Planner> PlanContext<'_, P> {
    fn plan_one(
        &self,
        i: usize,
        memory: &mut P::Memory,
        scratch: &mut Vec<Neighbour>,
        conflicts: &mut Vec<(usize, usize)>,
    ) -> Command {
        if self.arrived[i].is_some() {
            return Command::default();
        }
        let me = &self.agents[i];
        let range = self.scenario.sim.sensing_range;
        let cp = &self.scenario.conflict;
        scratch.clear();
        self.grid
            .for_each_within(self.positions, me.pos, range, |j, _| {
                if j == i {
                    return;
                }
                let o = &self.agents[j];
                let arrived = self.arrived[j].is_some();
                let (_, sigma) = closest_approach(me.pos - o.pos, me.vel - o.vel, cp.horizon);
                let conflict = sigma - me.radius - o.radius < cp.distance;
                if conflict && !arrived && j > i {
                    conflicts.push((i, j));
                }
                let priority_ratio = if self.beliefs && !arrived {
                    self.hub.ratio(i, j, me.priority)
                } else {
                    1.0
                };
                scratch.push(Neighbour {
                    index: j,
                    id: o.id,
                    pos: o.pos,
                    vel: o.vel,
                    radius: o.radius,
                    arrived,
                    conflict,
                    priority_ratio,
                });
            });
        let view = AgentView {
            index: i,
            agent: me,
            neighbours: scratch,
            world: self.world,
            conflict: cp,
            time: self.time,
            dt: self.scenario.sim.dt,
        };
        self.planner.plan(&view, memory)
    }
}
