//! The human-readable summary `faca run` prints.

use std::io::{self, Write};

use faca_core::negotiation::Outcome;
use faca_core::result::RunResult;

fn opt(x: Option<f64>, digits: usize) -> String {
    x.map_or_else(|| "-".into(), |v| format!("{v:.digits$}"))
}

/// Writes the metrics table, per-agent arrivals and the dialogues.
pub fn print(out: &mut impl Write, r: &RunResult, wall_s: f64, quiet: bool) -> io::Result<()> {
    let m = &r.metrics;
    let n = r.agents.len();
    writeln!(
        out,
        "faca run: scenario `{}`, {} agents, planner {}, negotiator {}, seed {}",
        r.scenario.name, n, r.planner, r.negotiator, r.seed
    )?;
    writeln!(
        out,
        "{} steps of {} s ({:.2} s simulated) in {:.3} s wall: {} agent-steps, {:.0} per second\n",
        r.steps,
        r.scenario.sim.dt,
        r.sim_time,
        wall_s,
        r.agent_steps,
        r.agent_steps as f64 / wall_s.max(1e-9)
    )?;
    let rows: Vec<(&str, String)> = vec![
        (
            "success",
            format!("{} ({}/{} arrived)", m.success, m.arrived, m.agents),
        ),
        ("ttg_mean (s)", opt(m.ttg_mean, 2)),
        ("makespan (s)", opt(m.makespan, 2)),
        ("mmd (m)", opt(m.mmd, 3)),
        ("min_distance (m)", opt(m.min_distance, 3)),
        ("collisions", m.collisions.to_string()),
        ("obstacle_collisions", m.obstacle_collisions.to_string()),
        ("wall_crossings", m.wall_crossings.to_string()),
        ("flow_rate (1/(m s))", opt(m.flow_rate, 3)),
        ("priority_order_match", m.priority_order_match.to_string()),
        ("kendall_tau", opt(m.kendall_tau, 3)),
        ("fairness_violations", m.fairness_violations.to_string()),
        (
            "negotiations",
            format!(
                "{} ({} agreed, {} messages)",
                m.negotiations, m.agreements, m.messages
            ),
        ),
    ];
    writeln!(out, "{:<22} value", "metric")?;
    for (k, v) in &rows {
        writeln!(out, "{k:<22} {v}")?;
    }
    if m.invalid_commands > 0 {
        writeln!(out, "{:<22} {}", "invalid_commands", m.invalid_commands)?;
    }
    if quiet {
        return Ok(());
    }

    writeln!(out, "\nagents (by arrival):")?;
    writeln!(
        out,
        "{:>4}  {:<13} {:>8} {:>8} {:>10} {:>8}",
        "id", "role", "prio0", "prio", "arrival", "min_d"
    )?;
    let mut order: Vec<_> = r.agents.iter().collect();
    order.sort_by(|a, b| {
        let ta = a.arrival_time.unwrap_or(f64::INFINITY);
        let tb = b.arrival_time.unwrap_or(f64::INFINITY);
        ta.total_cmp(&tb).then(a.id.cmp(&b.id))
    });
    for a in order {
        writeln!(
            out,
            "{:>4}  {:<13} {:>8.2} {:>8.2} {:>10} {:>8}",
            a.id,
            a.role,
            a.initial_priority,
            a.final_priority,
            a.arrival_time
                .map_or_else(|| "never".into(), |t| format!("{t:.2} s")),
            opt(a.min_distance, 3),
        )?;
    }
    if !r.priority_changes.is_empty() {
        let first = &r.priority_changes[0];
        let n = r.priority_changes.len();
        writeln!(
            out,
            "\n{n} priority change{} (first at t = {:.2} s, {})",
            if n == 1 { "" } else { "s" },
            first.t,
            first.cause
        )?;
    }
    if !r.safety_events.is_empty() {
        writeln!(out, "\nsafety events:")?;
        for e in &r.safety_events {
            writeln!(
                out,
                "  t = {:>7.2} s  {:<9} agents {:?} at ({:.2}, {:.2})",
                e.t, e.kind, e.agents, e.at.x, e.at.y
            )?;
        }
    }
    if !r.dialogues.is_empty() {
        writeln!(out, "\ndialogues:")?;
        for d in &r.dialogues {
            let outcome = match &d.outcome {
                Outcome::Agreed { agreement } => {
                    format!("agreed: robot {} goes first", agreement.winner)
                }
                Outcome::NoAgreement => "no agreement".into(),
                Outcome::Unfinished => "unfinished at the end of the run".into(),
            };
            writeln!(
                out,
                "\n  robots {} and {} at t = {:.2} s ({}), {}",
                d.robots[0], d.robots[1], d.started_at, d.reason, outcome
            )?;
            for msg in &d.messages {
                writeln!(
                    out,
                    "    [{:>6.2} s] robot {}: {}",
                    msg.sent_at, msg.speaker, msg.text
                )?;
                if let Some(note) = &msg.note {
                    writeln!(out, "             note: {note}")?;
                }
            }
        }
    }
    Ok(())
}
