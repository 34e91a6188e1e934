//! Stills, GIF and charts of the default run: real files, decoded back.

mod common;

use std::collections::HashSet;

use faca_planners::PlannerKind;
use faca_viz::{CellStats, GifOptions, MetricStat, PlotOptions};

/// Decodes a PNG into (width, height, RGBA bytes).
fn decode_png(path: &std::path::Path) -> (u32, u32, Vec<u8>) {
    let dec = png::Decoder::new(std::fs::File::open(path).unwrap());
    let mut reader = dec.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!(info.color_type, png::ColorType::Rgba, "{}", path.display());
    buf.truncate(info.buffer_size());
    (info.width, info.height, buf)
}

#[test]
fn plot_of_the_default_run_is_a_png_of_the_stated_size_with_agent_colours() {
    let (run, traj) = common::run(PlannerKind::Faca, 1);
    assert_eq!(run.agents.len(), 8);
    let path = common::out_dir().join("plot.png");
    let opts = PlotOptions::default();
    faca_viz::plot(&run, &traj, &path, &opts).unwrap();
    println!("plot: {}", path.display());
    let (w, h, px) = decode_png(&path);
    assert_eq!((w, h), (opts.width, opts.height));
    let pixels: Vec<[u8; 3]> = px.chunks_exact(4).map(|p| [p[0], p[1], p[2]]).collect();
    let white = pixels.iter().filter(|p| **p == [255, 255, 255]).count();
    assert!(
        white < pixels.len() * 97 / 100,
        "almost blank: {white} white pixels"
    );
    // The first agents' colours (Tableau 10), drawn exactly at path centres.
    let colours: [[u8; 3]; 5] = [
        [31, 119, 180],
        [255, 127, 14],
        [44, 160, 44],
        [214, 39, 40],
        [148, 103, 189],
    ];
    let near = |p: &[u8; 3], c: &[u8; 3]| (0..3).all(|k| (p[k] as i32 - c[k] as i32).abs() <= 12);
    let present: HashSet<usize> = pixels
        .iter()
        .filter_map(|p| colours.iter().position(|c| near(p, c)))
        .collect();
    assert!(present.len() >= 4, "agent colours present: {present:?}");
    for c in colours {
        let n = pixels.iter().filter(|p| near(p, &c)).count();
        assert!(n > 200, "colour {c:?} has only {n} pixels");
    }
}

#[test]
fn svg_output_parses_and_holds_the_paths_and_labels() {
    let (run, traj) = common::run(PlannerKind::Faca, 4);
    let path = common::out_dir().join("plot.svg");
    faca_viz::plot(&run, &traj, &path, &PlotOptions::default()).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    let doc = roxmltree::Document::parse(&text).expect("the SVG is well-formed XML");
    let root = doc.root_element();
    assert_eq!(root.tag_name().name(), "svg");
    assert_eq!(root.attribute("width"), Some("1000"));
    let polylines = doc
        .descendants()
        .filter(|n| n.has_tag_name("polyline"))
        .count();
    assert!(polylines >= 8, "{polylines} polylines");
    let texts: Vec<String> = doc
        .descendants()
        .filter(|n| n.has_tag_name("text"))
        .filter_map(|n| n.text().map(str::to_string))
        .collect();
    assert!(
        texts.iter().any(|t| t.starts_with("FACA")),
        "title missing: {texts:?}"
    );
    assert!(
        texts.iter().any(|t| t.contains("medical")),
        "labels missing"
    );
}

#[test]
fn unknown_extension_is_refused() {
    let (run, traj) = common::run(PlannerKind::Faca, 20);
    let err = faca_viz::plot(
        &run,
        &traj,
        common::out_dir().join("x.jpg"),
        &PlotOptions::default(),
    )
    .unwrap_err();
    assert!(err.to_string().contains(".png or .svg"), "{err}");
}

#[test]
fn compare_draws_one_panel_per_planner() {
    let kinds = [PlannerKind::Faca, PlannerKind::Apf, PlannerKind::Mpc];
    let runs: Vec<_> = kinds.iter().map(|&k| common::run(k, 2)).collect();
    let refs: Vec<_> = runs.iter().map(|(r, t)| (r, t)).collect();
    let path = common::out_dir().join("compare.png");
    let opts = PlotOptions {
        width: 560,
        height: 560,
        ..PlotOptions::default()
    };
    faca_viz::compare(&refs, &path, &opts).unwrap();
    println!("compare: {}", path.display());
    let (w, h, _) = decode_png(&path);
    assert_eq!((w, h), (3 * 560, 560));
}

#[test]
fn gif_decodes_with_the_expected_frame_count() {
    let (run, traj) = common::run(PlannerKind::Faca, 2);
    let opts = GifOptions {
        frame_step: 6,
        width: 480,
        height: 440,
        ..GifOptions::default()
    };
    let path = common::out_dir().join("replay.gif");
    faca_viz::gif(&run, &traj, &path, &opts).unwrap();
    println!("gif: {}", path.display());
    let expected = faca_viz::gif_frame_count(traj.len(), opts.frame_step);
    assert_eq!(
        expected,
        traj.len().div_ceil(6) + usize::from((traj.len() - 1) % 6 != 0)
    );
    let mut dec = gif::DecodeOptions::new();
    dec.set_color_output(gif::ColorOutput::RGBA);
    let mut dec = dec.read_info(std::fs::File::open(&path).unwrap()).unwrap();
    assert_eq!((dec.width(), dec.height()), (480, 440));
    let mut frames = 0;
    let mut distinct = HashSet::new();
    while let Some(f) = dec.read_next_frame().unwrap() {
        frames += 1;
        distinct.insert(f.buffer.to_vec());
    }
    assert_eq!(frames, expected);
    assert!(
        distinct.len() > expected / 2,
        "the agents move: {} distinct frames",
        distinct.len()
    );
}

#[test]
fn trajectory_decimation_keeps_the_last_state() {
    let (_, full) = common::run(PlannerKind::Faca, 1);
    let (_, dec) = common::run(PlannerKind::Faca, 7);
    assert_eq!(
        dec.len(),
        (full.len() - 1) / 7 + 1 + usize::from((full.len() - 1) % 7 != 0)
    );
    assert_eq!(dec.positions.last(), full.positions.last());
    assert_eq!(dec.times.last(), full.times.last());
    assert!((dec.dt_record - 7.0 * full.dt_record).abs() < 1e-9);
    // The trace CSV round-trips to the same trajectory.
    let mut csv = String::from("t,agent,x,y,vx,vy\n");
    for (t, f) in full.times.iter().zip(&full.positions) {
        for (id, p) in full.ids.iter().zip(f) {
            csv.push_str(&format!("{t},{id},{},{},0,0\n", p[0], p[1]));
        }
    }
    let parsed = faca_viz::Trajectory::from_trace_csv(&csv, 7).unwrap();
    assert_eq!(parsed.positions, dec.positions);
}

#[test]
fn bar_charts_write_three_pngs() {
    let stat = |m: f64, c: f64| MetricStat {
        mean: Some(m),
        ci95: Some(c),
    };
    let mut cells = Vec::new();
    for (si, scen) in ["free", "obstacle", "gap"].iter().enumerate() {
        for (pi, pl) in ["faca", "apf", "mpc"].iter().enumerate() {
            let k = (si * 3 + pi) as f64;
            cells.push(CellStats {
                label: format!("{scen}, 8 agents"),
                planner: pl.to_string(),
                scenario: scen.to_string(),
                ttg: stat(50.0 + k, 2.0),
                mmd: stat(0.5 + 0.1 * k, 0.05),
                fr: if *pl == "mpc" && *scen == "gap" {
                    MetricStat::default()
                } else {
                    stat(0.2 + 0.01 * k, 0.01)
                },
            });
        }
    }
    let dir = common::out_dir().join("charts");
    let paths = faca_viz::bar_charts(&cells, &dir).unwrap();
    assert_eq!(paths.len(), 3);
    for p in &paths {
        let (w, h, px) = decode_png(p);
        assert!(w >= 520 && h == 460);
        assert!(
            px.chunks_exact(4).any(|p| p[..3] == [31, 119, 180]),
            "faca's bar colour in {}",
            p.display()
        );
    }
    println!("charts: {}", dir.display());
}
