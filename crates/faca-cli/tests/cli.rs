//! The `faca` binary as a user runs it: defaults, outputs, and bad input.

use std::path::Path;
use std::process::{Command, Output};

fn faca(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_faca"))
        .args(args)
        .output()
        .expect("faca runs")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn default_run_prints_metrics_arrivals_and_dialogues() {
    let o = faca(&["run"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(
        out.contains("scenario `gap`, 8 agents, planner faca, negotiator rule, seed 0"),
        "{out}"
    );
    for needle in [
        "ttg_mean",
        "mmd",
        "flow_rate",
        "kendall_tau",
        "agents (by arrival)",
        "dialogues:",
        "conflict warning",
    ] {
        assert!(out.contains(needle), "missing {needle}:\n{out}");
    }
    assert!(
        out.contains("success                true (8/8 arrived)"),
        "{out}"
    );
}

#[test]
fn json_output_is_complete_and_bit_identical_for_a_seed() {
    let dir = tempfile::tempdir().expect("tempdir");
    let a = dir.path().join("a.json");
    let b = dir.path().join("b.json");
    for (path, threads) in [(&a, "1"), (&b, "2")] {
        let o = faca(&[
            "run",
            "--preset",
            "obstacle",
            "--agents",
            "4",
            "--seed",
            "5",
            "--threads",
            threads,
            "--json",
            path.to_str().expect("utf-8"),
            "--quiet",
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    let (ta, tb) = (std::fs::read(&a).expect("a"), std::fs::read(&b).expect("b"));
    assert_eq!(ta, tb, "same seed, different thread count: different bytes");
    let v: serde_json::Value = serde_json::from_slice(&ta).expect("valid JSON");
    let m = &v["metrics"];
    for key in [
        "ttg_mean",
        "makespan",
        "mmd",
        "min_distance",
        "collisions",
        "flow_rate",
        "success",
        "arrived",
        "priority_order_match",
        "kendall_tau",
        "fairness_violations",
        "negotiations",
    ] {
        assert!(m.get(key).is_some(), "metrics.{key} missing");
    }
    assert!(m["flow_rate"].is_null(), "no gap, no flow rate");
    assert_eq!(v["agents"].as_array().map(Vec::len), Some(4));
    assert!(v["dialogues"].as_array().is_some_and(|d| !d.is_empty()));
    assert_eq!(v["scenario"]["name"], "obstacle");
    assert!(v["planner_params"]["k_a"].is_number());
}

#[test]
fn trace_has_one_row_per_agent_and_step() {
    let dir = tempfile::tempdir().expect("tempdir");
    let trace = dir.path().join("t.csv");
    let json = dir.path().join("r.json");
    let o = faca(&[
        "run",
        "--preset",
        "free",
        "--agents",
        "4",
        "--trace",
        trace.to_str().expect("utf-8"),
        "--json",
        json.to_str().expect("utf-8"),
        "-q",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&trace).expect("trace");
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("t,agent,x,y,vx,vy"));
    let steps =
        serde_json::from_str::<serde_json::Value>(&std::fs::read_to_string(&json).expect("json"))
            .expect("json")["steps"]
            .as_u64()
            .expect("steps");
    assert_eq!(lines.clone().count() as u64, (steps + 1) * 4);
    for line in lines {
        let fields: Vec<f64> = line
            .split(',')
            .map(|f| f.parse().expect("number"))
            .collect();
        assert_eq!(fields.len(), 6);
        assert!(fields.iter().all(|f| f.is_finite()));
    }
}

#[test]
fn help_explains_every_flag() {
    let o = faca(&["run", "--help"]);
    let h = stdout(&o);
    for flag in [
        "--preset",
        "--agents",
        "--seed",
        "--planner",
        "--negotiator",
        "--json",
        "--trace",
        "--set",
        "--threads",
    ] {
        assert!(h.contains(flag), "{flag} missing from help");
    }
    assert!(stdout(&faca(&["--help"])).contains("run"));
}

#[test]
fn shipped_scenario_files_equal_the_presets() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios");
    for preset in ["free", "obstacle", "gap", "circle"] {
        let file =
            std::fs::read_to_string(dir.join(format!("{preset}.toml"))).expect("shipped file");
        let o = faca(&["scenario", "--preset", preset, "--agents", "8"]);
        assert_eq!(
            stdout(&o),
            file,
            "scenarios/{preset}.toml is stale: regenerate it with `faca scenario`"
        );
    }
    // And running the file is running the preset.
    let dir2 = tempfile::tempdir().expect("tempdir");
    let (a, b) = (dir2.path().join("a.json"), dir2.path().join("b.json"));
    let file = dir.join("gap.toml");
    faca(&[
        "run",
        file.to_str().expect("utf-8"),
        "--seed",
        "2",
        "--json",
        a.to_str().expect("utf-8"),
        "-q",
    ]);
    faca(&[
        "run",
        "--preset",
        "gap",
        "--seed",
        "2",
        "--json",
        b.to_str().expect("utf-8"),
        "-q",
    ]);
    let metrics = |p: &Path| {
        serde_json::from_str::<serde_json::Value>(&std::fs::read_to_string(p).expect("json"))
            .expect("json")["metrics"]
            .clone()
    };
    assert_eq!(metrics(&a), metrics(&b));
}

#[test]
fn every_shipped_scenario_runs_to_success() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .expect("scenarios/")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    assert!(files.len() >= 5);
    for f in files {
        let o = faca(&["run", f.to_str().expect("utf-8"), "-q"]);
        assert!(o.status.success(), "{}: {}", f.display(), stderr(&o));
        assert!(
            stdout(&o).contains("success                true"),
            "{}:\n{}",
            f.display(),
            stdout(&o)
        );
    }
}

const GOOD: &str = r#"name = "two"

[[agents]]
id = 0
start = [-10.0, 0.0]
goal = [10.0, 0.0]
max_speed = 2.0

[[agents]]
id = 1
start = [10.0, 0.0]
goal = [-10.0, 0.0]
max_speed = 2.0
"#;

/// Runs `faca run` on `text` and checks the failure is one clear line.
fn refused(text: &str, needles: &[&str]) {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("bad.toml");
    std::fs::write(&path, text).expect("write");
    let o = faca(&["run", path.to_str().expect("utf-8")]);
    let err = stderr(&o);
    assert!(!o.status.success(), "accepted:\n{text}");
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "not one line: {err}");
    assert!(err.contains("bad.toml:"), "no file and line: {err}");
    for n in needles {
        assert!(err.contains(n), "`{n}` missing from: {err}");
    }
}

#[test]
fn bad_scenarios_are_refused_with_file_line_field_and_value() {
    refused(
        &GOOD.replace("[[agents]]\nid = 1", "[[agents\nid = 1"),
        &["bad.toml:9"],
    );
    refused(
        &GOOD.replace("max_speed = 2.0\n\n", "max_sped = 2.0\n\n"),
        &["bad.toml:7", "max_sped"],
    );
    refused(
        &GOOD.replacen("max_speed = 2.0", "max_speed = -2.0", 1),
        &["bad.toml:7", "agents[0].max_speed", "-2"],
    );
    refused(
        &format!("{GOOD}\n[[obstacles]]\ncenter = [10.0, 0.5]\nradius = 3.0\n"),
        &["bad.toml:6", "agents[0].goal", "[10, 0]", "obstacles[0]"],
    );
    refused(
        "name = \"empty\"\nagents = []\n",
        &["bad.toml:2", "agents", "0 agents"],
    );
    refused(
        &GOOD.replace("start = [10.0, 0.0]", "start = [-10.0, 0.0]"),
        &["bad.toml:11", "agents[1].start", "[-10, 0]", "same spot"],
    );
    refused(
        &format!("{GOOD}\n[planner.faca]\nk_q = 1.0\n"),
        &["bad.toml:16", "planner.faca.k_q"],
    );
    refused(
        &format!("{GOOD}\n[sim]\ndt = 0\n"),
        &["bad.toml:16", "sim.dt", "0"],
    );
}

#[test]
fn bad_flags_are_refused_without_panic() {
    for args in [
        &["run", "--preset", "gap", "--agents", "0"][..],
        &["run", "--preset", "free", "--agents", "17"],
        &["run", "--set", "sim.dt=-1"],
        &["run", "no-such-file.toml"],
        &["run", "--threads", "0"],
    ] {
        let o = faca(args);
        let err = stderr(&o);
        assert!(!o.status.success(), "{args:?} accepted");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
    }
}

#[test]
fn experiment_command_writes_its_outputs_and_refuses_bad_files() {
    let dir = tempfile::tempdir().expect("tempdir");
    let file = dir.path().join("tiny.toml");
    std::fs::write(
        &file,
        "name = \"tiny\"\nseeds = 2\n[[grid]]\nscenarios = [\"free\"]\nagents = [2]\nplanners = [\"faca\", \"orca\"]\n",
    )
    .expect("write");
    let out = dir.path().join("out");
    let o = faca(&[
        "experiment",
        file.to_str().expect("utf-8"),
        "--out",
        out.to_str().expect("utf-8"),
        "--jobs",
        "2",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("4 runs in"), "{}", stdout(&o));
    for f in [
        "runs.csv",
        "summary.csv",
        "summary.json",
        "report.md",
        "runs.jsonl",
        "experiment.toml",
    ] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    std::fs::write(
        &file,
        "name = \"tiny\"\nseeds = 2\n[[grid]]\nscenarios = [\"free\"]\nplaners = [\"faca\"]\n",
    )
    .expect("write");
    let o = faca(&["experiment", file.to_str().expect("utf-8")]);
    let err = stderr(&o);
    assert!(!o.status.success());
    assert!(
        err.contains("tiny.toml:5") && err.contains("planers"),
        "{err}"
    );
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    let o = faca(&[
        "experiment",
        "merge",
        "--out",
        out.to_str().expect("utf-8"),
        "/no/such/dir",
    ]);
    assert!(!o.status.success() && !stderr(&o).contains("panicked"));
}

#[test]
fn pictures_of_a_run_and_a_comparison_are_written() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = |f: &str| dir.path().join(f).to_str().expect("utf-8").to_string();
    let o = faca(&[
        "run",
        "--preset",
        "gap",
        "--agents",
        "4",
        "--plot",
        &p("run.png"),
        "--gif",
        &p("run.gif"),
        "--html",
        &p("run.html"),
        "-q",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let png = std::fs::read(p("run.png")).expect("png");
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    assert_eq!(&std::fs::read(p("run.gif")).expect("gif")[..6], b"GIF89a");
    let html = std::fs::read_to_string(p("run.html")).expect("html");
    assert!(html.contains("<canvas") && !html.contains("http://") && !html.contains("https://"));
    let o = faca(&[
        "compare",
        "--planners",
        "faca,orca",
        "--preset",
        "free",
        "--agents",
        "4",
        "--plot",
        &p("cmp.svg"),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        std::fs::read_to_string(p("cmp.svg"))
            .expect("svg")
            .starts_with("<svg")
            || std::fs::read_to_string(p("cmp.svg"))
                .expect("svg")
                .starts_with("<?xml")
    );
    let o = faca(&["run", "--plot", &p("run.bmp"), "-q"]);
    assert!(
        !o.status.success() && stderr(&o).contains(".png or .svg"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn bench_times_the_step_loop_and_its_phases() {
    let o = faca(&["bench", "--agents", "200", "--steps", "5", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).expect("json");
    assert_eq!(v["steps"], 5);
    assert_eq!(v["agent_steps"], 1000);
    assert!(v["agent_steps_per_s"].as_f64().is_some_and(|x| x > 0.0));
    for phase in [
        "neighbours",
        "negotiation",
        "planning",
        "integration",
        "metrics",
    ] {
        assert!(
            v["phases_s"][phase].as_f64().is_some_and(|x| x >= 0.0),
            "{phase}"
        );
    }
    let o = faca(&[
        "bench",
        "--planner",
        "orca",
        "--agents",
        "100",
        "--steps",
        "3",
    ]);
    assert!(
        o.status.success() && stdout(&o).contains("ns per agent-step"),
        "{}",
        stdout(&o)
    );
}
