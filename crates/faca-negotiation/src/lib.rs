//! # faca-negotiation
//!
//! Backends for [`faca_core::negotiation::Negotiator`]:
//! [`NoNegotiation`] (the paper's "without LLM" rows: beliefs stay equal)
//! and [`RuleNegotiator`] (offline, deterministic dialogue).

use faca_core::negotiation::{Negotiator, Reply, Turn};

pub mod rule;

pub use rule::RuleNegotiator;

/// No negotiation at all: every belief stays "equal" for the whole run.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoNegotiation;

impl Negotiator for NoNegotiation {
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

/// The negotiator called `name` (`none` or `rule`).
pub fn by_name(name: &str) -> Option<Box<dyn Negotiator>> {
    match name {
        "none" => Some(Box::new(NoNegotiation)),
        "rule" => Some(Box::new(RuleNegotiator)),
        _ => None,
    }
}
