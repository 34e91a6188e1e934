//! The offline, deterministic rule-based negotiator (method.md section 7).

use std::collections::BTreeMap;

use faca_core::negotiation::{Agreement, Claim, Message, Negotiator, Reply, Turn};

/// States role, mission, priority and distance to goal in generated
/// sentences. Consensus rule: higher priority wins; ties go to the shorter
/// distance to goal, then to the lower id.
///
/// The dialogue runs: the opener states its case; the other states its own
/// and either yields (consensus) or claims right of way; in the latter case
/// the opener confirms by yielding. Two or three messages.
#[derive(Debug, Clone, Copy, Default)]
pub struct RuleNegotiator;

/// Whether robot `a` (priority, distance, id) has right of way over `b`.
pub fn wins(a: (f64, f64, u32), b: (f64, f64, u32)) -> bool {
    if a.0 != b.0 {
        return a.0 > b.0;
    }
    if a.1 != b.1 {
        return a.1 < b.1;
    }
    a.2 < b.2
}

impl RuleNegotiator {
    fn last_claim_of(history: &[Message], speaker: u32) -> Option<Claim> {
        history
            .iter()
            .rev()
            .find(|m| m.speaker == speaker)
            .and_then(|m| m.claim)
    }
}

impl Negotiator for RuleNegotiator {
    fn name(&self) -> &str {
        "rule"
    }

    fn reply(&self, turn: &Turn<'_>) -> Reply {
        let me = turn.me;
        let other = turn.other;
        let claim = Claim {
            priority: me.priority,
            distance_to_goal: me.distance_to_goal,
        };
        let intro = format!(
            "I am robot {} ({}), {}. My priority is {:.2} and I am {:.1} m from my goal.",
            me.id, me.role, me.mission, me.priority, me.distance_to_goal
        );
        let Some(theirs) = Self::last_claim_of(turn.history, other) else {
            return Reply {
                text: format!("Robot {other}, conflict warning. {intro}"),
                claim: Some(claim),
                ..Default::default()
            };
        };
        let mine = (me.priority, me.distance_to_goal, me.id);
        let their = (theirs.priority, theirs.distance_to_goal, other);
        let winner = if wins(mine, their) { me.id } else { other };
        let agreement = Agreement {
            winner,
            priorities: BTreeMap::from([(me.id, me.priority), (other, theirs.priority)]),
        };
        let reason = if mine.0 != their.0 {
            "priority"
        } else if mine.1 != their.1 {
            "distance to goal (our priorities are equal)"
        } else {
            "id order (our priorities and distances are equal)"
        };
        let proposed = turn
            .history
            .last()
            .and_then(|m| m.agreement.as_ref())
            .filter(|_| turn.history.last().is_some_and(|m| m.speaker == other));
        let yields = "I will yield: reducing speed and giving way. Proceed safely.";
        let text = match (winner == other, proposed.is_some()) {
            (true, true) => format!(
                "Understood, robot {other}. Your mission takes precedence by {reason}. {yields}"
            ),
            (true, false) => format!(
                "Acknowledged, robot {other}. {intro} Your mission takes precedence by {reason}. {yields}"
            ),
            (false, _) => format!(
                "Acknowledged, robot {other}. {intro} My mission takes precedence by {reason}. I will keep my heading; please give way."
            ),
        };
        Reply {
            text,
            claim: Some(claim),
            agreement: Some(agreement),
            ..Default::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn consensus_rule_orders_priority_then_distance_then_id() {
        assert!(wins((4.0, 50.0, 9), (3.0, 1.0, 0)));
        assert!(wins((3.0, 1.0, 9), (3.0, 2.0, 0)));
        assert!(wins((3.0, 1.0, 0), (3.0, 1.0, 9)));
        assert!(!wins((3.0, 1.0, 9), (3.0, 1.0, 0)));
    }
}
