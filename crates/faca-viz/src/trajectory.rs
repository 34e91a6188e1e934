//! Recorded positions of a run.

use faca_core::planner::AgentState;

use crate::VizError;

/// Positions of every agent over time, as recorded while a simulation ran.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Trajectory {
    /// Nominal time between two recorded frames (s): the simulation step
    /// times the recorder's decimation.
    pub dt_record: f64,
    /// The agents' ids, in the order of each frame's positions.
    pub ids: Vec<u32>,
    /// Time of each frame (s), increasing.
    pub times: Vec<f64>,
    /// `positions[frame][agent]`, `[x, y]` in metres.
    pub positions: Vec<Vec<[f64; 2]>>,
}

impl Trajectory {
    /// A recorder that keeps every `every`-th pushed state (1 keeps all;
    /// 0 is taken as 1). The last pushed state is always kept, so the
    /// trajectory ends where the run ended.
    pub fn recorder(every: usize) -> TrajectoryRecorder {
        TrajectoryRecorder {
            every: every.max(1),
            pushed: 0,
            traj: Trajectory::default(),
            pending: None,
        }
    }

    /// Number of frames.
    pub fn len(&self) -> usize {
        self.times.len()
    }

    /// True if no frame was recorded.
    pub fn is_empty(&self) -> bool {
        self.times.is_empty()
    }

    /// Index of agent `id` in the frames.
    pub fn index_of(&self, id: u32) -> Option<usize> {
        self.ids.iter().position(|&i| i == id)
    }

    /// The frame at or just before `t` (the first frame before the start).
    pub fn frame_at(&self, t: f64) -> usize {
        match self.times.partition_point(|&x| x <= t + 1e-9) {
            0 => 0,
            k => k - 1,
        }
    }

    /// Position of agent `id` at time `t` (the frame at or just before).
    pub fn position_at(&self, id: u32, t: f64) -> Option<[f64; 2]> {
        let a = self.index_of(id)?;
        self.positions.get(self.frame_at(t))?.get(a).copied()
    }

    /// Parses the CLI's trace CSV (`t,agent,x,y,vx,vy`, one row per agent
    /// and step, header first), keeping every `every`-th time step.
    pub fn from_trace_csv(text: &str, every: usize) -> Result<Trajectory, VizError> {
        let every = every.max(1);
        let mut times: Vec<f64> = Vec::new();
        let mut frames: Vec<Vec<(u32, [f64; 2])>> = Vec::new();
        for (n, line) in text.lines().enumerate() {
            let line = line.trim();
            if line.is_empty() || (n == 0 && line.starts_with('t')) {
                continue;
            }
            let f: Vec<&str> = line.split(',').collect();
            let bad = || VizError::Input(format!("trace line {}: expected t,agent,x,y,...", n + 1));
            if f.len() < 4 {
                return Err(bad());
            }
            let t: f64 = f[0].parse().map_err(|_| bad())?;
            let id: u32 = f[1].parse().map_err(|_| bad())?;
            let x: f64 = f[2].parse().map_err(|_| bad())?;
            let y: f64 = f[3].parse().map_err(|_| bad())?;
            if times.last() != Some(&t) {
                times.push(t);
                frames.push(Vec::new());
            }
            frames.last_mut().expect("pushed").push((id, [x, y]));
        }
        let mut rec = Trajectory::recorder(every);
        for (t, f) in times.iter().zip(&frames) {
            let ids: Vec<u32> = f.iter().map(|p| p.0).collect();
            let pos: Vec<[f64; 2]> = f.iter().map(|p| p.1).collect();
            rec.push_raw(*t, &ids, pos);
        }
        let traj = rec.finish();
        if traj.is_empty() {
            return Err(VizError::Input("the trace has no rows".into()));
        }
        Ok(traj)
    }
}

/// Builds a [`Trajectory`] from states pushed after every simulation step
/// (see [`Trajectory::recorder`]).
#[derive(Debug, Clone)]
pub struct TrajectoryRecorder {
    every: usize,
    pushed: usize,
    traj: Trajectory,
    /// The last pushed state if it was not kept.
    pending: Option<(f64, Vec<[f64; 2]>)>,
}

impl TrajectoryRecorder {
    /// Records the agents' states at time `t` (push the initial state,
    /// then once after every step).
    pub fn push(&mut self, t: f64, agents: &[AgentState]) {
        if self.traj.ids.is_empty() && self.pushed == 0 {
            self.traj.ids = agents.iter().map(|a| a.id).collect();
        }
        let pos = agents.iter().map(|a| [a.pos.x, a.pos.y]).collect();
        self.keep(t, pos);
    }

    fn push_raw(&mut self, t: f64, ids: &[u32], pos: Vec<[f64; 2]>) {
        if self.pushed == 0 {
            self.traj.ids = ids.to_vec();
        }
        self.keep(t, pos);
    }

    fn keep(&mut self, t: f64, pos: Vec<[f64; 2]>) {
        if self.pushed.is_multiple_of(self.every) {
            self.traj.times.push(t);
            self.traj.positions.push(pos);
            self.pending = None;
        } else {
            self.pending = Some((t, pos));
        }
        if self.pushed == 1 {
            // The first step gives the simulation's dt.
            if let Some(&t0) = self.traj.times.first() {
                self.traj.dt_record = (t - t0) * self.every as f64;
            }
        }
        self.pushed += 1;
    }

    /// The trajectory, ending with the last pushed state.
    pub fn finish(mut self) -> Trajectory {
        if let Some((t, pos)) = self.pending.take() {
            self.traj.times.push(t);
            self.traj.positions.push(pos);
        }
        self.traj
    }
}
