//! Runs every example of the workspace's root package (built by `cargo test` before the tests
//! run) and checks what it prints, so the examples users start from keep working.
//!
//! `cargo test --test it -- examples::` alone does not build the examples: it runs whatever binaries an
//! earlier build left (`cargo build --examples` builds them).

use std::path::PathBuf;
use std::process::Command;

/// The built example `name`: `target/<profile>/examples/<name>`, beside this test's `deps/`.
fn example(name: &str) -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    let profile_dir = exe
        .parent()
        .and_then(|deps| deps.parent())
        .expect("target/<profile>/deps/<test>");
    profile_dir
        .join("examples")
        .join(format!("{name}{}", std::env::consts::EXE_SUFFIX))
}

/// Runs an example, asserts it succeeded, and returns what it printed.
fn run(name: &str) -> String {
    let path = example(name);
    let output = Command::new(&path).output().unwrap_or_else(|e| {
        panic!(
            "running {}: {e} (`cargo test` builds the examples; with `--test it` alone \
                 it does not: `cargo build --examples` does)",
            path.display()
        )
    });
    let stdout = String::from_utf8_lossy(&output.stdout).into_owned();
    assert!(
        output.status.success(),
        "{name} failed ({}):\n{stdout}\n{}",
        output.status,
        String::from_utf8_lossy(&output.stderr)
    );
    stdout
}

/// The number right after `marker` on the first line holding it.
fn number_after(text: &str, marker: &str) -> f64 {
    let rest = text
        .lines()
        .find_map(|l| l.split_once(marker).map(|(_, rest)| rest))
        .unwrap_or_else(|| panic!("no line holding {marker:?} in:\n{text}"));
    rest.split_whitespace()
        .next()
        .and_then(|w| w.parse().ok())
        .unwrap_or_else(|| panic!("no number after {marker:?} in {rest:?}"))
}

#[test]
fn grasp_frame_prints_the_eighteen_features() {
    let out = run("grasp_frame");
    assert!(out.contains("18 features: ["), "{out}");
    assert!(out.contains("virtual radius"), "{out}");
}

#[test]
fn custom_hand_collects_the_pairs_it_asks_for() {
    let out = run("custom_hand");
    assert!(
        out.lines()
            .any(|l| l.starts_with("collected 200 pairs over 10 triangles")),
        "{out}"
    );
}

#[test]
fn forest_csv_learns_its_table_and_reloads_the_model() {
    let out = run("forest_csv");
    // y1 = sin(3 x1) + x2², y2 = x1 x3 without noise: 100 trees explain nearly all of it
    // (0.986 when written).
    let cv = number_after(&out, "5-fold R²: ");
    assert!(cv > 0.95, "5-fold R² {cv}:\n{out}");
    // The reloaded model fits its own training rows better than held-out folds.
    let train = number_after(&out, "reloaded; training R² ");
    assert!(train > cv && train <= 1.0, "training R² {train}:\n{out}");
    let importances: Vec<f64> = out
        .lines()
        .filter_map(|l| l.strip_prefix("importance of "))
        .map(|l| number_after(l, ": "))
        .collect();
    assert_eq!(importances.len(), 3, "{out}");
    // They sum to one; each is printed to three decimals.
    assert!(
        (importances.iter().sum::<f64>() - 1.0).abs() < 2e-3,
        "{out}"
    );
}

#[test]
fn pom_control_reaches_every_waypoint() {
    let out = run("pom_control");
    let waypoints: Vec<&str> = out.lines().filter(|l| l.starts_with("waypoint")).collect();
    assert!(!waypoints.is_empty(), "{out}");
    assert!(
        waypoints.iter().all(|l| l.contains(": Reached in")),
        "{out}"
    );
    assert!(out.contains("wrote an L"), "{out}");
}

#[test]
fn servo_emulator_refuses_the_oversized_step() {
    let out = run("servo_emulator");
    assert!(out.contains("a 0.5 rad step is refused: true"), "{out}");
    assert!(out.contains("after 10 steps:"), "{out}");
}
