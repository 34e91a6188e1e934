//! Experiments end to end: outputs, job-count independence, shards, resume,
//! and failures kept as data.

use std::path::{Path, PathBuf};

use faca_experiment::{ExperimentSpec, Options, merge, run};

const SMALL: &str = r#"
name = "small"
seeds = 3

[[grid]]
scenarios = ["free", "gap"]
agents = [4]
planners = ["faca", "ripna"]
negotiators = ["rule"]
"#;

fn opts(out: &Path, jobs: usize) -> Options {
    Options {
        jobs: Some(jobs),
        seeds: None,
        shard: None,
        resume: false,
        out: out.to_path_buf(),
        progress: false,
    }
}

fn spec(text: &str) -> ExperimentSpec {
    ExperimentSpec::from_toml_str(text, "small.toml").expect("valid")
}

fn read(dir: &Path, file: &str) -> String {
    std::fs::read_to_string(dir.join(file)).unwrap_or_else(|e| panic!("{file}: {e}"))
}

const OUTPUTS: [&str; 4] = ["runs.csv", "summary.csv", "summary.json", "report.md"];

#[test]
fn summary_matches_a_recomputation_from_runs_csv() {
    let dir = tempfile::tempdir().expect("tempdir");
    let records = run(&spec(SMALL), Path::new("."), &opts(dir.path(), 2)).expect("runs");
    assert_eq!(records.len(), 2 * 2 * 3);
    let mut runs = csv::Reader::from_path(dir.path().join("runs.csv")).expect("runs.csv");
    let header = runs.headers().expect("header").clone();
    let col = |name: &str| header.iter().position(|h| h == name).expect(name);
    let rows: Vec<csv::StringRecord> = runs.records().map(|r| r.expect("row")).collect();
    assert_eq!(rows.len(), 12);
    let mut summary = csv::Reader::from_path(dir.path().join("summary.csv")).expect("summary.csv");
    let sh = summary.headers().expect("header").clone();
    let scol = |name: &str| sh.iter().position(|h| h == name).expect(name);
    let cells: Vec<csv::StringRecord> = summary.records().map(|r| r.expect("row")).collect();
    assert_eq!(cells.len(), 4);
    for cell in &cells {
        let mine: Vec<&csv::StringRecord> = rows
            .iter()
            .filter(|r| {
                r[col("scenario")] == cell[scol("scenario")]
                    && r[col("planner")] == cell[scol("planner")]
            })
            .collect();
        assert_eq!(mine.len(), 3);
        for metric in ["ttg_mean", "mmd", "min_distance", "negotiations"] {
            let v: Vec<f64> = mine
                .iter()
                .filter_map(|r| r[col(metric)].parse::<f64>().ok())
                .collect();
            let n: usize = cell[scol(&format!("{metric}_n"))].parse().expect("n");
            assert_eq!(n, v.len(), "{metric}");
            if v.is_empty() {
                continue;
            }
            let mean = v.iter().sum::<f64>() / v.len() as f64;
            let got: f64 = cell[scol(&format!("{metric}_mean"))].parse().expect("mean");
            assert!(
                (got - mean).abs() < 1e-9 * mean.abs().max(1.0),
                "{metric}: {got} vs {mean}"
            );
            if v.len() > 1 {
                let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (v.len() - 1) as f64)
                    .sqrt();
                let got: f64 = cell[scol(&format!("{metric}_std"))].parse().expect("std");
                assert!(
                    (got - sd).abs() < 1e-9 * sd.max(1.0),
                    "{metric} std: {got} vs {sd}"
                );
            }
        }
        let ok = mine
            .iter()
            .filter(|r| &r[col("status")] == "success")
            .count();
        let rate: f64 = cell[scol("success_rate")].parse().expect("rate");
        assert!((rate - ok as f64 / 3.0).abs() < 1e-12);
    }
    assert!(read(dir.path(), "report.md").contains("12 runs"));
}

#[test]
fn job_count_and_sharding_do_not_change_the_results() {
    let s = spec(SMALL);
    let one = tempfile::tempdir().expect("tempdir");
    let two = tempfile::tempdir().expect("tempdir");
    run(&s, Path::new("."), &opts(one.path(), 1)).expect("jobs 1");
    run(&s, Path::new("."), &opts(two.path(), 2)).expect("jobs 2");
    for f in OUTPUTS {
        assert_eq!(
            read(one.path(), f),
            read(two.path(), f),
            "{f} differs between --jobs 1 and 2"
        );
    }
    let shards: Vec<PathBuf> = (1..=2)
        .map(|k| {
            let d = tempfile::tempdir().expect("tempdir").keep();
            let mut o = opts(&d, 2);
            o.shard = Some((k, 2));
            let part = run(&s, Path::new("."), &o).expect("shard");
            assert_eq!(part.len(), 6);
            d
        })
        .collect();
    let merged = tempfile::tempdir().expect("tempdir");
    merge(&shards, merged.path()).expect("merge");
    for f in OUTPUTS {
        assert_eq!(
            read(one.path(), f),
            read(merged.path(), f),
            "{f} differs after merging shards"
        );
    }
    for d in shards {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn an_interrupted_experiment_resumes_to_the_same_outputs() {
    let s = spec(SMALL);
    let whole = tempfile::tempdir().expect("tempdir");
    run(&s, Path::new("."), &opts(whole.path(), 2)).expect("uninterrupted");
    // Interrupt: keep the first 5 finished runs and half of a sixth line,
    // as a kill during a write would leave; the final outputs never came.
    let cut = tempfile::tempdir().expect("tempdir");
    std::fs::copy(
        whole.path().join("experiment.toml"),
        cut.path().join("experiment.toml"),
    )
    .expect("copy");
    let lines: Vec<String> = read(whole.path(), "runs.jsonl")
        .lines()
        .map(String::from)
        .collect();
    let mut partial = lines[..5].join("\n");
    partial.push('\n');
    partial.push_str(&lines[5][..lines[5].len() / 2]);
    std::fs::write(cut.path().join("runs.jsonl"), partial).expect("write");
    let mut o = opts(cut.path(), 2);
    o.resume = true;
    let records = run(&s, Path::new("."), &o).expect("resumed");
    assert_eq!(records.len(), 12);
    for f in OUTPUTS {
        assert_eq!(
            read(whole.path(), f),
            read(cut.path(), f),
            "{f} differs after resuming"
        );
    }
}

#[test]
fn a_run_that_cannot_run_is_a_row_and_the_others_complete() {
    let dir = tempfile::tempdir().expect("tempdir");
    std::fs::write(
        dir.path().join("broken.toml"),
        "name = \"broken\"\nagents = []\n",
    )
    .expect("write");
    let text = r#"
name = "with-a-broken-file"
seeds = 2
[[grid]]
scenarios = ["broken.toml", "free"]
agents = [4]
planners = ["faca"]
"#;
    let out = dir.path().join("out");
    let records = run(&spec(text), dir.path(), &opts(&out, 2)).expect("runs");
    assert_eq!(records.len(), 4);
    let errors: Vec<_> = records.iter().filter(|r| r.status == "error").collect();
    assert_eq!(errors.len(), 2);
    assert!(
        errors[0]
            .message
            .as_deref()
            .is_some_and(|m| m.contains("0 agents")),
        "{errors:?}"
    );
    assert_eq!(records.iter().filter(|r| r.status == "success").count(), 2);
    let report = read(&out, "report.md");
    assert!(
        report.contains("Runs that did not complete") && report.contains("broken.toml"),
        "{report}"
    );
}

#[test]
fn bad_experiment_files_are_refused_with_the_reason() {
    for (text, needle) in [
        (
            "name = \"x\"\nseeds = 0\n[[grid]]\nscenarios = [\"free\"]\nplanners = [\"faca\"]\n",
            "seeds = 0",
        ),
        (
            "name = \"x\"\nseeds = 1\n[[grid]]\nscenarios = [\"nowhere\"]\nplanners = [\"faca\"]\n",
            "nowhere",
        ),
        (
            "name = \"x\"\nseeds = 1\n[[grid]]\nscenarios = [\"free\"]\nplanners = [\"warp\"]\n",
            "warp",
        ),
        (
            "name = \"x\"\nseeds = 1\n[[grid]]\nscenarios = [\"free\"]\nagents = [40]\nplanners = [\"faca\"]\n",
            "at most 16",
        ),
        ("name = \"x\"\nseeds = 1\nbogus = 2\n", "bogus"),
    ] {
        let e = ExperimentSpec::from_toml_str(text, "x.toml").expect_err(needle);
        assert!(
            e.to_string().contains(needle) || e.to_string().contains("1 to 16"),
            "{e}"
        );
    }
}
