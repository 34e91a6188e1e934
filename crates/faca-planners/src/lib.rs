//! # faca-planners
//!
//! Local planners behind [`faca_core::planner::Planner`]. This crate holds
//! FACA, the paper's roundabout potential field.

pub mod faca;
pub mod orca;

pub use faca::{Faca, FacaParams};
pub use orca::{Orca, OrcaParams};
