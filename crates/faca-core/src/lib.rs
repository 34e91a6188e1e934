//! # faca-core
//!
//! The world model and deterministic simulator of faca: geometry, static
//! world (obstacles, walls with gaps), scenarios and presets, uniform-grid
//! neighbour search, the [`Planner`](planner::Planner) and
//! [`Negotiator`](negotiation::Negotiator) interfaces, the negotiation
//! protocol, and the paper's metrics.
//!
//! ```
//! use faca_core::{presets::Preset, planner::{AgentView, Command, Planner}, geometry::Vec2};
//! use faca_core::negotiation::{Negotiator, Reply, Turn};
//! use faca_core::sim::Simulation;
//!
//! /// Straight to the goal at full speed.
//! struct Straight;
//! impl Planner for Straight {
//!     type Memory = ();
//!     fn name(&self) -> &str { "straight" }
//!     fn plan(&self, v: &AgentView<'_>, _: &mut ()) -> Command {
//!         (v.agent.goal - v.agent.pos).clamp_length_max(v.agent.max_speed).into()
//!     }
//! }
//! struct Silent;
//! impl Negotiator for Silent {
//!     fn name(&self) -> &str { "none" }
//!     fn negotiates(&self) -> bool { false }
//!     fn reply(&self, _: &Turn<'_>) -> Reply { Reply::default() }
//! }
//!
//! let scenario = Preset::Free.build(1);
//! let result = Simulation::new(scenario, Straight, Box::new(Silent), 0)?.run();
//! assert!(result.metrics.success);
//! # Ok::<(), faca_core::scenario::ScenarioError>(())
//! ```

pub mod geometry;
pub mod grid;
pub mod metrics;
pub mod negotiation;
pub mod params;
pub mod planner;
pub mod presets;
pub mod result;
pub mod scenario;
pub mod sim;
pub mod world;
