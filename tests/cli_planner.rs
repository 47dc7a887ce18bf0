//! `--planner greedy|mpc|graph` on the simulated experiments: under the `physical` rule with the
//! exact map, greedy loses the letter C at a joint stop while `mpc` (the plant's exact
//! feasibility) and `graph` write it; the JSON says which planner ran; bad planner input exits 2.

use crate::common;

use common::{dexmanip, ok, s, text};

fn letters(json: &std::path::Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(json).expect("the JSON was written")).expect("JSON")
}

#[test]
fn under_the_joint_stops_mpc_and_graph_write_the_c_that_greedy_loses() {
    let d = tempfile::tempdir().unwrap();
    let mut reached = Vec::new();
    for planner in ["greedy", "mpc", "graph"] {
        let json = d.path().join(format!("{planner}.json"));
        ok(&[
            "write",
            "C",
            "--controller",
            "model",
            "--rule",
            "physical",
            "--planner",
            planner,
            "--json",
            s(&json),
        ]);
        let v = letters(&json);
        assert_eq!(v["run"]["planner"], planner);
        reached.push(v["letters"][0]["waypoints_reached"].as_u64().unwrap());
    }
    assert_eq!(reached, [0, 4, 4], "greedy, mpc, graph");
}

#[test]
fn bad_planner_input_exits_2_before_any_work() {
    let d = tempfile::tempdir().unwrap();
    common::fixtures(d.path());
    let map = d.path().join("map.bin");
    // The fixture map's pairs carry their lost steps, so it has a feasibility model; the same
    // map without it is refused for mpc, saying how to get one.
    let bare = d.path().join("bare.bin");
    pom_control::LearnedMap::load(&map)
        .unwrap()
        .without_feasibility()
        .save(&bare)
        .unwrap();
    let model = ["write", "C", "--controller", "model"];
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            [&model[..], &["--patience", "3"]].concat(),
            "--patience is a parameter of --planner mpc",
        ),
        (
            [&model[..], &["--planner", "mpc", "--horizon", "0"]].concat(),
            "horizon",
        ),
        (
            [&model[..], &["--planner", "mpc", "--horizon", "1000"]].concat(),
            "horizon",
        ),
        (
            [&model[..], &["--planner", "mpc", "--risk-weight-mm", "inf"]].concat(),
            "risk_weight",
        ),
        (
            [&model[..], &["--planner", "mpc", "--min-survival", "1.5"]].concat(),
            "min_survival",
        ),
        (
            vec!["write", "C", "--map", s(&bare), "--planner", "mpc"],
            "no feasibility model",
        ),
        (
            vec!["workspace", "--object", "1", "--planner", "mpc"],
            "give --controller",
        ),
        (
            vec!["eval", "steps", "--controller", "model", "--planner", "mpc"],
            "does not apply",
        ),
    ];
    for (args, word) in cases {
        let json = d.path().join("out.json");
        let mut all = args.clone();
        all.extend(["--json", s(&json)]);
        let out = dexmanip(&all);
        assert_eq!(
            out.status.code(),
            Some(2),
            "{args:?}: {}",
            text(&out.stderr)
        );
        assert!(
            text(&out.stderr).contains(word),
            "{args:?}: {}",
            text(&out.stderr)
        );
        assert!(!json.exists(), "{args:?}: nothing written");
    }
}
