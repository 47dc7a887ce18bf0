//! The root package's integration tests, one test binary: each file of `tests/` is a module of it
//! (`cargo test --test it -- run_twin::` runs one file's tests). One binary links the workspace
//! once and instantiates its generics once, where 25 binaries did it 25 times (CI's build,
//! docs/performance.md "CI"); its tests share the test threads, so a file with one slow test no
//! longer leaves a core idle.

mod common;

mod cli_bounded_fits;
mod cli_bounds;
mod cli_control;
mod cli_grasp;
mod cli_limits;
mod cli_outputs;
mod cli_planner;
mod cli_plant;
mod cli_servo;
mod cli_stdout;
mod cli_track;
mod cli_track_files;
mod cli_transfer;
mod demo;
mod demo_vision;
mod examples;
mod learn;
mod peer_dynamixel;
mod peer_energy;
mod peer_forest;
mod peer_grasp_frame;
mod peer_tag_tracker;
mod run_twin;
mod seams;
mod vision_loop;

/// Every file of a `tests/` whose package builds one `it` binary (`autotests = false`: this root
/// package and each crate with a `tests/it.rs`) is a module of that binary, so that a new test
/// file is not left out of the build without a word.
#[test]
fn every_test_file_is_a_module_of_its_packages_it_binary() {
    use std::fs;
    use std::path::Path;

    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut dirs = vec![root.join("tests")];
    for entry in fs::read_dir(root.join("crates")).expect("crates/ lists") {
        let tests = entry.expect("a crates/ entry").path().join("tests");
        if tests.join("it.rs").is_file() {
            dirs.push(tests);
        }
    }
    assert_eq!(
        dirs.len(),
        7,
        "the root and six crates build one `it` binary each: {dirs:?}"
    );
    let mut missing = Vec::new();
    for dir in &dirs {
        let it = fs::read_to_string(dir.join("it.rs")).expect("it.rs reads");
        let modules: Vec<&str> = it
            .lines()
            .filter_map(|l| l.strip_prefix("mod ")?.strip_suffix(';'))
            .collect();
        for entry in fs::read_dir(dir).expect("tests/ lists") {
            let path = entry.expect("a tests/ entry").path();
            let Some(stem) = path.file_stem().and_then(|s| s.to_str()) else {
                continue;
            };
            let is_module =
                path.extension().is_some_and(|e| e == "rs") || path.join("mod.rs").is_file();
            if is_module && stem != "it" && !modules.contains(&stem) {
                missing.push(path);
            }
        }
    }
    assert!(
        missing.is_empty(),
        "not a module of its package's tests/it.rs: {missing:?}"
    );
}
