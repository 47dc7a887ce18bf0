//! End to end: `dexmanip demo` at small sizes through the library API. The pipeline runs, every
//! file is written, and the report's figures are the JSON's.

use dexmanip::demo::{self, DemoError, DemoParams, DemoResults, FIGURES, figure_stem};

fn small() -> DemoParams {
    DemoParams::quick()
        .pairs(1500)
        .triangles(30)
        .trees(12)
        .folds(3)
        .waypoints(20)
        .random_run(4)
        .seed(5)
}

/// The part of the report under the rule named `rule`.
fn rule_part<'a>(report: &'a str, rule: &str) -> &'a str {
    report
        .split("\n# Under the ")
        .find(|s| s.starts_with(&format!("{rule} rule")))
        .unwrap_or_else(|| panic!("no part for the {rule} rule"))
}

/// The report's line of the section headed `heading` that starts with `start`.
fn line<'a>(report: &'a str, heading: &str, start: &str) -> &'a str {
    let section = report
        .split("\n## ")
        .find(|s| s.starts_with(heading))
        .unwrap_or_else(|| panic!("no section {heading:?}"));
    section
        .lines()
        .find(|l| l.starts_with(start))
        .unwrap_or_else(|| panic!("no line {start:?} in {heading:?}"))
}

fn cells(line: &str) -> Vec<&str> {
    line.trim_matches('|').split('|').map(str::trim).collect()
}

#[test]
fn the_demo_runs_and_the_report_is_the_json() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("out");
    let results = demo::run(&small(), &out, &mut ()).expect("the demo runs");

    for f in demo::files(&small()) {
        assert!(out.join(&f).is_file(), "{f} written");
    }
    for (stem, _) in FIGURES {
        for rule in ["paper", "physical"] {
            let stem = figure_stem(stem, rule);
            let png = std::fs::read(out.join(format!("plots/{stem}.png"))).expect("png");
            assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "{stem}.png is a PNG");
            let svg = std::fs::read_to_string(out.join(format!("plots/{stem}.svg"))).expect("svg");
            assert!(svg.starts_with("<svg"), "{stem}.svg is an SVG");
        }
    }
    let leftovers: Vec<_> = std::fs::read_dir(&out)
        .expect("list")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");

    // Both rules ran, each recorded in its dataset and map.
    assert_eq!(results.runs.len(), 2);
    for run in &results.runs {
        let name = run.name();
        let pairs = underactuated_energy::Pairs::load(&out.join(format!("pairs-{name}.bin")))
            .expect("dataset");
        assert_eq!(pairs.len(), 1500);
        assert_eq!(pairs.provenance().map(|p| p.rule), Some(run.rule));
        let map = pom_control::LearnedMap::load(out.join(format!("map-{name}.bin")))
            .expect("the model loads");
        assert_eq!(map.info().rule, Some(run.rule));
        assert_eq!(run.table_one.learned.len(), 5);
        assert_eq!(run.table_one.model.len(), 5);
        assert!(run.table_one.learned.iter().all(|r| r.waypoints == 20));
        assert_eq!(run.letters.learned.len(), 5);
        assert_eq!(run.tros.model.len(), 4);
        assert_eq!(run.alphabet.learned.len(), 26);
        assert_eq!(run.contact_change.learned.len(), 1);
        assert_eq!(run.random_run.runs.len(), 4);
        assert_eq!(run.r2.as_ref().map(|cv| cv.folds.len()), Some(3));
        // The quick preset writes nothing through the cameras (`tests/demo_vision.rs` does).
        assert!(run.vision.is_none());
    }
    assert_eq!(
        results.runs[0].rule,
        underactuated_energy::ValidityRule::paper()
    );
    assert_eq!(
        results.runs[1].rule,
        underactuated_energy::ValidityRule::physical()
    );

    // The JSON is the value returned, and the report is rendered from it.
    let json = std::fs::read_to_string(out.join("results.json")).expect("json");
    let parsed: DemoResults = serde_json::from_str(&json).expect("parses");
    assert_eq!(parsed, results);
    let report = std::fs::read_to_string(out.join("report.md")).expect("report");
    assert_eq!(report, demo::render(&parsed));
    assert!(!report.contains("Through the cameras"));

    // Each rule's letters by planner: greedy with both maps, MPC with the learned map (its file
    // carries a feasibility model), the graph planner's oracle bound; the C on three objects.
    for run in &parsed.runs {
        let names: Vec<(&str, &str)> = run
            .planners
            .iter()
            .map(|p| (p.planner.as_str(), p.map.as_str()))
            .collect();
        assert_eq!(
            names,
            [
                ("greedy", "learned"),
                ("mpc", "learned"),
                ("greedy", "model"),
                ("graph", "model")
            ]
        );
        let reached = |i: usize| -> usize {
            run.planners[i]
                .letters
                .iter()
                .map(|l| l.waypoints_reached)
                .sum()
        };
        assert!(reached(3) >= reached(2), "the oracle bound is no lower");
        assert!(run.planners.iter().all(|p| p.figure_seven.len() == 3));
        assert!(rule_part(&report, run.name()).contains("## Planners"));
    }

    // And its cells are the JSON's numbers, checked here independently of the renderer.
    for run in &parsed.runs {
        let part = rule_part(&report, run.name());
        let t = &run.table_one;
        for ((l, m), p) in t.learned.iter().zip(&t.model).zip(&parsed.paper_table_one) {
            let row = cells(line(part, "Table I", &format!("| {} |", l.object)));
            let cell = |c: usize, d: f64| format!("{c}/{:.1}", d * 100.0);
            assert_eq!(row[3], cell(p.completed_100, p.traveled_100));
            assert_eq!(row[4], cell(l.completed_100, l.traveled_100));
            assert_eq!(row[5], cell(m.completed_100, m.traveled_100));
            assert_eq!(row[6], cell(p.completed_300, p.traveled_300));
            assert_eq!(row[7], cell(l.completed_300, l.traveled_300));
            assert_eq!(row[8], cell(m.completed_300, m.traveled_300));
        }
        let cv = run.r2.as_ref().expect("cross-validated");
        let r2 = cells(line(part, "Learned map", "| **mean** |"));
        let k = cv.folds.len();
        for (f, fold) in cv.folds.iter().enumerate() {
            assert_eq!(r2[f + 1], format!("{:.4}", fold.mean));
        }
        assert_eq!(r2[k + 1], format!("**{:.4}**", cv.mean.mean));
        assert_eq!(r2[k + 2], "0.965");
        for (l, m) in run.letters.learned.iter().zip(&run.letters.model) {
            let row = cells(line(part, "Handwriting", &format!("| {} |", l.letter)));
            assert_eq!(row[1], l.waypoints.to_string());
            assert_eq!(row[2], format!("{:.2}", l.ptp * 100.0));
            assert_eq!(row[4], format!("{:.1}", l.time));
            assert_eq!(row[5], format!("{:.1}", m.time));
            assert_eq!(row[13], if m.reached { "yes" } else { "no" });
        }
        for (stem, _) in FIGURES {
            let stem = figure_stem(stem, run.name());
            assert!(
                report.contains(&format!("](plots/{stem}.png)")),
                "{stem} embedded"
            );
        }
    }
    for s in &parsed.stages {
        let row = cells(line(&report, "Stage times", &format!("| {} |", s.stage)));
        assert_eq!(row[1], format!("{:.2}", s.seconds));
    }
    // The summary puts each rule's Table I totals beside the paper's.
    let summary = cells(line(&report, "Both rules", "| Table I, 300 iterations |"));
    assert_eq!(summary[1], "2088/2500 (83.5%)");
    let total: usize = parsed.runs[0]
        .table_one
        .learned
        .iter()
        .map(|r| r.completed_300)
        .sum();
    assert!(
        summary[2].starts_with(&format!("{total}/100 ")),
        "{summary:?}"
    );
}

#[test]
fn the_same_seed_gives_the_same_files_and_results() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = small()
        .pairs(400)
        .triangles(8)
        .trees(4)
        .folds(0)
        .waypoints(5);
    let mut a = demo::run(&p, &dir.path().join("a"), &mut ()).expect("first run");
    let mut b = demo::run(&p, &dir.path().join("b"), &mut ()).expect("second run");
    assert!(
        a.runs.iter().all(|r| r.r2.is_none()),
        "0 folds skip the cross-validation"
    );
    a.stages.clear();
    b.stages.clear();
    assert_eq!(a, b);
    // The data files (results.json and report.md hold the stage times).
    let data = demo::files(&p)
        .into_iter()
        .filter(|f| !demo::FILES.contains(&f.as_str()));
    for f in data {
        let read = |d: &str| std::fs::read(dir.path().join(d).join(&f)).expect("read");
        assert!(read("a") == read("b"), "{f} differs between runs");
    }
}

#[test]
fn a_file_as_the_output_directory_is_refused_before_anything_runs() {
    let dir = tempfile::tempdir().expect("tempdir");
    let file = dir.path().join("report");
    std::fs::write(&file, b"not a directory").expect("write");
    match demo::run(&small(), &file, &mut ()) {
        Err(DemoError::OutDir { path, reason }) => {
            assert_eq!(path, file);
            assert_eq!(reason, "exists and is not a directory");
        }
        other => panic!("expected OutDir, got {other:?}"),
    }
    assert_eq!(std::fs::read(&file).expect("untouched"), b"not a directory");
    assert!(matches!(
        demo::run(&small().folds(1), &dir.path().join("o"), &mut ()),
        Err(DemoError::InvalidParameter { name: "folds", .. })
    ));
    assert!(
        !dir.path().join("o").exists(),
        "nothing created for bad sizes"
    );
}

#[test]
fn the_command_runs_quick_and_refuses_a_file_with_exit_code_2() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("out");
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_dexmanip"))
        .args(["demo", "--quick", "--quiet", "--waypoints", "10", "--out"])
        .arg(&out)
        .output()
        .expect("runs");
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(
        run.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&run.stderr)
    );
    for stage in [
        "paper: collect pairs",
        "paper: 3-fold cross-validation",
        "physical: train the forest",
        "plots",
    ] {
        assert!(stdout.contains(stage), "{stage} timed in {stdout}");
    }
    assert!(
        stdout
            .lines()
            .last()
            .is_some_and(|l| l.starts_with("total ")),
        "{stdout}"
    );
    assert!(out.join("report.md").is_file());

    let file = dir.path().join("file");
    std::fs::write(&file, b"x").expect("write");
    let refused = std::process::Command::new(env!("CARGO_BIN_EXE_dexmanip"))
        .args(["demo", "--quick", "--out"])
        .arg(&file)
        .output()
        .expect("runs");
    assert_eq!(refused.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert!(stderr.contains("is not a directory"), "{stderr}");
}
