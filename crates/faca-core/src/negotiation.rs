//! Negotiation of right of way by dialogue (method.md section 7): the
//! [`Negotiator`] trait that backends implement, the message and transcript
//! types, and the protocol driver the simulator runs (turn taking, simulated
//! latency, consensus, beliefs, staleness).

use std::collections::{BTreeMap, HashMap};

use serde::{Deserialize, Serialize};

use crate::params::{NegotiationParams, TIME_EPS};

/// What a robot knows about itself when it speaks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Profile {
    /// Its id.
    pub id: u32,
    /// Its role.
    pub role: String,
    /// Its mission text.
    pub mission: String,
    /// Its current true priority.
    pub priority: f64,
    /// Its current distance to its goal (m).
    pub distance_to_goal: f64,
}

/// Facts a message states in machine-readable form (the rule backend uses
/// these; free-text backends may leave them out).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Claim {
    /// The speaker's stated priority.
    pub priority: f64,
    /// The speaker's stated distance to its goal (m).
    pub distance_to_goal: f64,
}

/// A machine-readable agreement: who has right of way, and the priorities
/// both sides will believe from now on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Agreement {
    /// Id of the robot that goes first.
    pub winner: u32,
    /// Agreed priority of each of the two robots, by id.
    pub priorities: BTreeMap<u32, f64>,
}

impl Agreement {
    /// Checks the agreement is about exactly the pair `(a, b)` with positive
    /// finite priorities and the winner being the higher one (or either on a
    /// tie).
    pub fn check(&self, a: u32, b: u32) -> Result<(), String> {
        if self.winner != a && self.winner != b {
            return Err(format!(
                "winner {} is not one of robots {a} and {b}",
                self.winner
            ));
        }
        let (Some(&pa), Some(&pb)) = (self.priorities.get(&a), self.priorities.get(&b)) else {
            return Err(format!("priorities must name exactly robots {a} and {b}"));
        };
        if self.priorities.len() != 2 {
            return Err(format!("priorities must name exactly robots {a} and {b}"));
        }
        if !(pa.is_finite() && pb.is_finite() && pa > 0.0 && pb > 0.0) {
            return Err(format!(
                "priorities must be positive numbers, got {pa} and {pb}"
            ));
        }
        let (pw, pl) = if self.winner == a { (pa, pb) } else { (pb, pa) };
        if pw < pl {
            return Err(format!(
                "winner {} has the lower agreed priority ({pw} < {pl})",
                self.winner
            ));
        }
        Ok(())
    }
}

/// One message of a dialogue, as kept in the transcript.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Message {
    /// Simulated time the message was written (s).
    pub sent_at: f64,
    /// Simulated time it reached the other robot (s).
    pub delivered_at: f64,
    /// Id of the speaker.
    pub speaker: u32,
    /// Id of the listener.
    pub listener: u32,
    /// The text.
    pub text: String,
    /// Stated facts, if machine-readable.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub claim: Option<Claim>,
    /// A proposed (or confirmed) agreement.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub agreement: Option<Agreement>,
    /// Prompt tokens spent, for model backends.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tokens_in: Option<u32>,
    /// Completion tokens spent, for model backends.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tokens_out: Option<u32>,
    /// Anything the backend or the protocol wants on record (a fallback and
    /// why, an ignored agreement and why).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
}

/// One turn: what the speaking robot's negotiator is given.
#[derive(Debug, Clone, Copy)]
pub struct Turn<'a> {
    /// The speaker, as it knows itself now.
    pub me: &'a Profile,
    /// The id of the robot it talks to.
    pub other: u32,
    /// The dialogue so far, oldest first.
    pub history: &'a [Message],
    /// 0 for the opening message.
    pub index: u32,
    /// The dialogue ends without agreement after this many messages.
    pub max_turns: u32,
}

/// What a negotiator returns for one turn.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Reply {
    /// The message text.
    pub text: String,
    /// Machine-readable facts stated in it.
    pub claim: Option<Claim>,
    /// A proposed or confirmed agreement.
    pub agreement: Option<Agreement>,
    /// Prompt tokens, for model backends.
    pub tokens_in: Option<u32>,
    /// Completion tokens, for model backends.
    pub tokens_out: Option<u32>,
    /// A note for the transcript.
    pub note: Option<String>,
}

/// A negotiation backend. The simulator drives the protocol (who speaks
/// when, latency, consensus); a backend only writes one message at a time,
/// so a rule engine and a language model plug in the same way.
pub trait Negotiator: Send + Sync {
    /// Short name, e.g. `rule`.
    fn name(&self) -> &str;

    /// False for the `none` backend: no dialogue ever starts.
    fn negotiates(&self) -> bool {
        true
    }

    /// Writes the speaker's next message.
    fn reply(&self, turn: &Turn<'_>) -> Reply;
}

/// How a dialogue ended.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum Outcome {
    /// Consensus reached; both robots now believe the agreed priorities.
    Agreed {
        /// The agreement.
        agreement: Agreement,
    },
    /// `max_turns` messages without consensus; beliefs unchanged.
    NoAgreement,
    /// Still under way when the run ended.
    Unfinished,
}

/// A whole dialogue between two robots.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Dialogue {
    /// The two robots' ids; the first opened the dialogue.
    pub robots: [u32; 2],
    /// Why it started.
    pub reason: String,
    /// Simulated start time (s).
    pub started_at: f64,
    /// Simulated end time (s), if it ended.
    pub ended_at: Option<f64>,
    /// Its outcome.
    pub outcome: Outcome,
    /// The messages, in order.
    pub messages: Vec<Message>,
}

#[derive(Debug, Clone, Copy)]
enum PairState {
    Agreed {
        /// Agreed priorities of the lower and higher index.
        p_lo: f64,
        p_hi: f64,
        versions: (u32, u32),
    },
    /// The last dialogue failed; `last` keeps the agreement before it,
    /// which still holds ("without agreement nothing changes").
    Failed {
        versions: (u32, u32),
        at: f64,
        last: Option<(f64, f64)>,
    },
}

#[derive(Debug, Clone)]
struct Session {
    dialogue: usize,
    /// Agent index of the robot that writes the next message.
    next_speaker: usize,
    /// When the message in flight (the dialogue's last) is delivered.
    due: f64,
    versions: (u32, u32),
}

/// The facts about one agent the protocol needs each step.
pub trait ProfileSource {
    /// The agent's profile right now.
    fn profile(&self, index: usize) -> Profile;
    /// How many times its true priority has changed.
    fn version(&self, index: usize) -> u32;
}

/// Runs dialogues and holds the agreements (beliefs) they produce.
#[derive(Debug, Default)]
pub struct NegotiationHub {
    params: NegotiationParams,
    sessions: BTreeMap<(usize, usize), Session>,
    pairs: HashMap<(usize, usize), PairState>,
    any_agreement: bool,
    dialogues: Vec<Dialogue>,
}

impl NegotiationHub {
    /// A hub with the given protocol parameters.
    pub fn new(params: NegotiationParams) -> Self {
        Self {
            params,
            ..Default::default()
        }
    }

    /// Believed priority ratio `rho_hat_j / rho_i` of agent `i` about agent
    /// `j`: the priority `j` stated in their last agreement over `i`'s own
    /// current priority `own` (a robot knows its own priority at once,
    /// method.md section 8); 1 ("equal") when they have never agreed.
    pub fn ratio(&self, i: usize, j: usize, own: f64) -> f64 {
        let key = (i.min(j), i.max(j));
        let agreed = match self.pairs.get(&key) {
            Some(PairState::Agreed { p_lo, p_hi, .. }) => Some((*p_lo, *p_hi)),
            Some(PairState::Failed { last, .. }) => *last,
            None => None,
        };
        match agreed {
            Some((p_lo, p_hi)) => (if i < j { p_hi } else { p_lo }) / own,
            None => 1.0,
        }
    }

    /// False until the first agreement: every belief is still "equal", so
    /// callers may skip [`NegotiationHub::ratio`] look-ups.
    pub fn has_beliefs(&self) -> bool {
        self.any_agreement
    }

    /// Delivers every message due by `now`, ends dialogues that reached
    /// consensus or ran out of turns, and has the next speaker of the others
    /// write its reply.
    pub fn deliver(&mut self, now: f64, negotiator: &dyn Negotiator, src: &impl ProfileSource) {
        let due: Vec<(usize, usize)> = self
            .sessions
            .iter()
            .filter(|(_, s)| s.due <= now + TIME_EPS)
            .map(|(k, _)| *k)
            .collect();
        for key in due {
            let Some(session) = self.sessions.get(&key).cloned() else {
                continue;
            };
            let d = &mut self.dialogues[session.dialogue];
            let consensus = consensus_of(&d.messages);
            if let Some(agreement) = consensus {
                let (lo, hi) = key;
                let id_lo = src.profile(lo).id;
                let id_hi = src.profile(hi).id;
                let p_lo = agreement.priorities[&id_lo];
                let p_hi = agreement.priorities[&id_hi];
                self.pairs.insert(
                    key,
                    PairState::Agreed {
                        p_lo,
                        p_hi,
                        versions: session.versions,
                    },
                );
                self.any_agreement = true;
                d.ended_at = Some(now);
                d.outcome = Outcome::Agreed { agreement };
                self.sessions.remove(&key);
                continue;
            }
            if d.messages.len() as u32 >= self.params.max_turns {
                d.ended_at = Some(now);
                d.outcome = Outcome::NoAgreement;
                let last = match self.pairs.get(&key) {
                    Some(PairState::Agreed { p_lo, p_hi, .. }) => Some((*p_lo, *p_hi)),
                    Some(PairState::Failed { last, .. }) => *last,
                    None => None,
                };
                self.pairs.insert(
                    key,
                    PairState::Failed {
                        versions: session.versions,
                        at: now,
                        last,
                    },
                );
                self.sessions.remove(&key);
                continue;
            }
            let speaker = session.next_speaker;
            let listener = if speaker == key.0 { key.1 } else { key.0 };
            self.speak(session.dialogue, speaker, listener, now, negotiator, src);
            if let Some(s) = self.sessions.get_mut(&key) {
                s.next_speaker = listener;
                s.due = now + self.params.message_latency;
            }
        }
    }

    /// Opens a dialogue for each conflicting pair `(i, j)` (agent indices,
    /// `i < j`, sorted) that has no fresh agreement and none under way.
    pub fn start(
        &mut self,
        now: f64,
        pairs: &[(usize, usize)],
        negotiator: &dyn Negotiator,
        src: &impl ProfileSource,
    ) {
        if !negotiator.negotiates() {
            return;
        }
        for &(i, j) in pairs {
            let key = (i, j);
            if self.sessions.contains_key(&key) {
                continue;
            }
            let versions = (src.version(i), src.version(j));
            let reason = match self.pairs.get(&key) {
                None => "conflict",
                Some(PairState::Agreed { versions: v, .. }) if *v == versions => continue,
                Some(PairState::Agreed { .. }) => "priority changed since the last agreement",
                Some(PairState::Failed {
                    versions: v, at, ..
                }) if *v == versions && now < at + self.params.retry_after - TIME_EPS => {
                    continue;
                }
                Some(PairState::Failed { .. }) => "retry after a dialogue without agreement",
            };
            let ids = [src.profile(i).id, src.profile(j).id];
            self.dialogues.push(Dialogue {
                robots: ids,
                reason: reason.into(),
                started_at: now,
                ended_at: None,
                outcome: Outcome::Unfinished,
                messages: Vec::new(),
            });
            let dialogue = self.dialogues.len() - 1;
            self.sessions.insert(
                key,
                Session {
                    dialogue,
                    next_speaker: j,
                    due: now + self.params.message_latency,
                    versions,
                },
            );
            self.speak(dialogue, i, j, now, negotiator, src);
        }
    }

    fn speak(
        &mut self,
        dialogue: usize,
        speaker: usize,
        listener: usize,
        now: f64,
        negotiator: &dyn Negotiator,
        src: &impl ProfileSource,
    ) {
        let me = src.profile(speaker);
        let other = src.profile(listener).id;
        let d = &mut self.dialogues[dialogue];
        let reply = negotiator.reply(&Turn {
            me: &me,
            other,
            history: &d.messages,
            index: d.messages.len() as u32,
            max_turns: self.params.max_turns,
        });
        let mut note = reply.note;
        let agreement = match reply.agreement {
            Some(a) => match a.check(me.id, other) {
                Ok(()) => Some(a),
                Err(why) => {
                    let why = format!("agreement ignored: {why}");
                    note = Some(match note {
                        Some(n) => format!("{n}; {why}"),
                        None => why,
                    });
                    None
                }
            },
            None => None,
        };
        d.messages.push(Message {
            sent_at: now,
            delivered_at: now + self.params.message_latency,
            speaker: me.id,
            listener: other,
            text: reply.text,
            claim: reply.claim,
            agreement,
            tokens_in: reply.tokens_in,
            tokens_out: reply.tokens_out,
            note,
        });
    }

    /// Number of dialogues started so far.
    pub fn dialogue_count(&self) -> usize {
        self.dialogues.len()
    }

    /// All dialogues so far.
    pub fn dialogues(&self) -> &[Dialogue] {
        &self.dialogues
    }

    /// Ends the run: dialogues still under way are kept as unfinished.
    pub fn into_dialogues(self) -> Vec<Dialogue> {
        self.dialogues
    }
}

/// Consensus after the last message: it carries an agreement that either
/// hands right of way to the listener (the speaker yields) or repeats the
/// listener's own last proposal (the speaker confirms).
fn consensus_of(messages: &[Message]) -> Option<Agreement> {
    let last = messages.last()?;
    let a = last.agreement.as_ref()?;
    if a.winner == last.listener {
        return Some(a.clone());
    }
    let previous = messages
        .iter()
        .rev()
        .skip(1)
        .find(|m| m.speaker == last.listener)?;
    (previous.agreement.as_ref() == Some(a)).then(|| a.clone())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn msg(speaker: u32, listener: u32, agreement: Option<Agreement>) -> Message {
        Message {
            sent_at: 0.0,
            delivered_at: 0.0,
            speaker,
            listener,
            text: String::new(),
            claim: None,
            agreement,
            tokens_in: None,
            tokens_out: None,
            note: None,
        }
    }

    fn agreement(winner: u32) -> Agreement {
        Agreement {
            winner,
            priorities: BTreeMap::from([(1, 4.0), (2, 2.0)]),
        }
    }

    #[test]
    fn yielding_or_confirming_is_consensus_proposing_is_not() {
        // Robot 2 yields to 1.
        assert!(consensus_of(&[msg(1, 2, None), msg(2, 1, Some(agreement(1)))]).is_some());
        // Robot 1 claims right of way: a proposal only.
        assert!(consensus_of(&[msg(2, 1, None), msg(1, 2, Some(agreement(1)))]).is_none());
        // ... which robot 2 then confirms.
        let proposal = Agreement {
            winner: 1,
            priorities: BTreeMap::from([(1, 4.0), (2, 2.0)]),
        };
        assert!(
            consensus_of(&[
                msg(2, 1, None),
                msg(1, 2, Some(proposal.clone())),
                msg(2, 1, Some(proposal))
            ])
            .is_some()
        );
    }

    #[test]
    fn agreement_check_refuses_strangers_and_inversions() {
        assert!(agreement(1).check(1, 2).is_ok());
        assert!(agreement(3).check(1, 2).is_err());
        assert!(
            agreement(2).check(1, 2).is_err(),
            "winner with lower priority"
        );
        assert!(agreement(1).check(1, 5).is_err());
    }
}

#[cfg(test)]
mod protocol_tests {
    use super::*;

    struct Two {
        priorities: [f64; 2],
        versions: [u32; 2],
    }

    impl ProfileSource for Two {
        fn profile(&self, index: usize) -> Profile {
            Profile {
                id: index as u32 + 10,
                role: "robot".into(),
                mission: String::new(),
                priority: self.priorities[index],
                distance_to_goal: 1.0,
            }
        }
        fn version(&self, index: usize) -> u32 {
            self.versions[index]
        }
    }

    /// States its priority; yields to a higher stated one.
    struct Stater;

    impl Negotiator for Stater {
        fn name(&self) -> &str {
            "stater"
        }
        fn reply(&self, turn: &Turn<'_>) -> Reply {
            let claim = Claim {
                priority: turn.me.priority,
                distance_to_goal: turn.me.distance_to_goal,
            };
            let theirs = turn.history.iter().rev().find(|m| m.speaker == turn.other);
            let agreement = theirs.and_then(|m| m.claim).map(|c| {
                let winner = if c.priority > turn.me.priority {
                    turn.other
                } else {
                    turn.me.id
                };
                Agreement {
                    winner,
                    priorities: BTreeMap::from([
                        (turn.me.id, turn.me.priority),
                        (turn.other, c.priority),
                    ]),
                }
            });
            Reply {
                text: "hello".into(),
                claim: Some(claim),
                agreement,
                ..Default::default()
            }
        }
    }

    #[test]
    fn beliefs_change_only_when_the_agreement_is_delivered() {
        let params = NegotiationParams {
            message_latency: 0.5,
            ..Default::default()
        };
        let mut hub = NegotiationHub::new(params);
        let mut src = Two {
            priorities: [1.0, 4.0],
            versions: [0, 0],
        };
        hub.start(0.0, &[(0, 1)], &Stater, &src);
        assert_eq!(
            hub.ratio(0, 1, src.priorities[0]),
            1.0,
            "nothing agreed yet"
        );
        hub.deliver(0.25, &Stater, &src);
        assert_eq!(
            hub.dialogues()[0].messages.len(),
            1,
            "first message still in flight"
        );
        hub.deliver(0.5, &Stater, &src);
        // Robot 1 (higher) answered and claimed right of way: a proposal.
        assert_eq!(hub.ratio(0, 1, src.priorities[0]), 1.0);
        hub.deliver(1.0, &Stater, &src);
        // Robot 0 yields at 1.0; its message arrives at 1.5.
        assert_eq!(hub.ratio(0, 1, src.priorities[0]), 1.0);
        hub.deliver(1.5, &Stater, &src);
        assert_eq!(hub.ratio(0, 1, src.priorities[0]), 4.0);
        assert_eq!(hub.ratio(1, 0, src.priorities[1]), 0.25);
        let d = &hub.dialogues()[0];
        assert_eq!(d.ended_at, Some(1.5));
        assert!(matches!(d.outcome, Outcome::Agreed { .. }));

        // A fresh agreement is not renegotiated ...
        hub.start(2.0, &[(0, 1)], &Stater, &src);
        assert_eq!(hub.dialogue_count(), 1);
        // ... a stale one is. Robot 1's priority drops to 0.5: robot 1 knows
        // at once, robot 0 keeps believing 4.0 until the dialogue completes.
        src.priorities = [1.0, 0.5];
        src.versions = [0, 1];
        hub.start(3.0, &[(0, 1)], &Stater, &src);
        assert_eq!(hub.dialogue_count(), 2);
        assert_eq!(
            hub.dialogues()[1].reason,
            "priority changed since the last agreement"
        );
        assert_eq!(hub.ratio(0, 1, src.priorities[0]), 4.0);
        assert_eq!(hub.ratio(1, 0, src.priorities[1]), 2.0);
        // Robot 1 answers at 3.5 and yields to robot 0 (delivered at 4.0).
        hub.deliver(3.5, &Stater, &src);
        assert_eq!(hub.ratio(0, 1, src.priorities[0]), 4.0);
        hub.deliver(4.0, &Stater, &src);
        assert_eq!(hub.ratio(0, 1, src.priorities[0]), 0.5);
        assert_eq!(hub.ratio(1, 0, src.priorities[1]), 2.0);
    }
}
