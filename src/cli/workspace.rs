//! `dexmanip workspace`: the reachable POM set of a grasp under a validity rule.

use std::path::{Path, PathBuf};
use std::time::Instant;

use grasp_frame::ContactTriangle;
use pom_control::TransitionMap;
use pom_control::experiments::{self, TABLE_ONE, TableOneParams};
use pom_control::workspace::{WorkspaceParams, reachable_set};
use serde::Serialize;
use underactuated_energy::ValidityRule;

use super::CliError;
use super::args::parse_rule;
use super::map::{ControllerChoice, load_learned};

/// Arguments of `dexmanip workspace`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Table I's object (1–5).
    #[arg(long, conflicts_with_all = ["sides_cm", "sides"])]
    pub object: Option<usize>,
    /// Or the contact triangle T, cm (as Table I gives it): "t12,t23,t31", e.g. 7.5,8,7.8.
    #[arg(long, conflicts_with = "sides")]
    pub sides_cm: Option<String>,
    /// The old name of `--sides-cm` (the same value, in cm): still read, with a note on stderr.
    #[arg(long, hide = true)]
    pub sides: Option<String>,
    /// The validity rule: `paper` or `physical`.
    #[arg(long, default_value = "paper", value_parser = parse_rule)]
    pub rule: ValidityRule,
    /// The lattice spacing in POM space at the start grasp, mm.
    #[arg(long, default_value_t = 1.0)]
    pub spacing_mm: f64,
    /// Table I's waypoints to test against the reachable set (seed as in `eval table1`).
    #[arg(long, default_value_t = 500)]
    pub waypoints: usize,
    /// Seed of the waypoints.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Also run Table I's protocol (300 iterations) with this map and count the reachable
    /// waypoints it missed.
    #[arg(long, value_enum)]
    pub controller: Option<ControllerChoice>,
    /// With `--controller`: what chooses each step (`--planner`) and the MPC's parameters.
    #[command(flatten)]
    pub planner: super::planner::PlannerArgs,
    /// The learned map, with `--controller learned`.
    #[arg(long)]
    pub map: Option<PathBuf>,
    /// The plant's hand: a hand model file (JSON, docs/model.md §1) instead of the built-in
    /// Model O (the map's own model); `--rule` applies to it (its file's `rule` does not).
    #[arg(long)]
    pub plant: Option<PathBuf>,
    /// Write the result as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Draw the reachable cloud here (three projections; `.png` or `.svg`).
    #[arg(long)]
    pub plot: Option<PathBuf>,
}

/// What `dexmanip workspace` reports (SI: metres).
#[derive(Debug, Serialize)]
pub struct WorkspaceReport {
    /// The rule's name and parts.
    pub rule: ValidityRule,
    /// With `--controller`: the plant's and the map's rule and hand, and whether they differ.
    pub(crate) run: Option<super::map::RunInfo>,
    /// The plant's hand (its model's name).
    pub plant_hand: String,
    /// The hand model file of `--plant` (omitted: the built-in Model O).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub plant_file: Option<String>,
    /// T, m.
    pub sides: [f64; 3],
    /// The Table I object, 0 for a triangle given by its sides.
    pub object: usize,
    /// The lattice spacing at the start grasp, m.
    pub spacing: f64,
    /// Nodes expanded.
    pub expanded: usize,
    /// Reached POM positions.
    pub reached: usize,
    /// Whether the fill stopped at its node limit.
    pub truncated: bool,
    /// Fraction of Table I's sphere (2.5 cm) within 1 mm of a reached POM.
    pub sphere_fraction: f64,
    /// Table I's waypoints within 1 mm of a reached POM.
    pub waypoints_inside: usize,
    /// Waypoints tested.
    pub waypoints: usize,
    /// With `--controller`: waypoints completed at 300 iterations.
    pub completed_300: Option<usize>,
    /// With `--controller`: waypoints inside the reachable set that the controller missed.
    pub missed_inside: Option<usize>,
    /// Seconds taken by the fill.
    pub fill_seconds: f64,
    /// The start POM, palm frame, m.
    pub start: [f64; 3],
    /// The reached POMs, palm frame, m.
    pub poms: Vec<[f64; 3]>,
}

/// The lattice spacings `reachable_set` accepts, mm (`WorkspaceParams`: 1e-4 to 0.01 m): checked
/// here in the flag's unit, before any work, so that the message names `--spacing-mm` and mm.
const SPACING_MM: (f64, f64) = (0.1, 10.0);

fn parse_sides(flag: &str, text: &str) -> Result<[f64; 3], CliError> {
    let v: Vec<f64> = text
        .split(',')
        .map(|c| c.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| CliError::BadInput(format!("{flag} {text:?}: three numbers in cm")))?;
    match v.as_slice() {
        [a, b, c] => Ok([*a, *b, *c]),
        _ => Err(CliError::BadInput(format!(
            "{flag} {text:?}: three numbers in cm, found {}",
            v.len()
        ))),
    }
}

/// `--spacing-mm`: in `SPACING_MM`, said in mm.
fn check_spacing_mm(mm: f64) -> Result<(), CliError> {
    let (lo, hi) = SPACING_MM;
    if mm >= lo && mm <= hi {
        Ok(())
    } else {
        Err(CliError::BadInput(format!(
            "--spacing-mm {mm}: the lattice spacing must lie in [{lo}, {hi}] mm"
        )))
    }
}

/// Runs `dexmanip workspace`.
///
/// # Errors
/// [`CliError::BadInput`] for a bad object, triangle, step, map or `--plant`, or a grasp that
/// cannot be formed; [`CliError::Failed`] when a run or a write fails.
pub fn run(args: &Args) -> Result<(), CliError> {
    if args.sides.is_some() {
        super::out::deprecated("--sides", "--sides-cm", "the same value, in cm");
    }
    check_spacing_mm(args.spacing_mm)?;
    let mut inputs: Vec<(&str, &Path)> = args.map.iter().map(|m| ("--map", m.as_path())).collect();
    inputs.extend(args.plant.iter().map(|p| ("--plant", p.as_path())));
    let mut outputs: Vec<(&str, &Path)> =
        args.json.iter().map(|j| ("--json", j.as_path())).collect();
    outputs.extend(args.plot.iter().map(|p| ("--plot", p.as_path())));
    crate::output::check_outputs(&inputs, &outputs)?;
    let sides = match (&args.sides_cm, &args.sides) {
        (Some(s), _) => Some(("--sides-cm", s)),
        (None, Some(s)) => Some(("--sides", s)),
        (None, None) => None,
    };
    let sides_flag = sides.map_or("--sides-cm", |(flag, _)| flag);
    let (object, sides_cm) = match (&args.object, sides) {
        (Some(n), None) => {
            let o = TABLE_ONE.iter().find(|o| o.object == *n).ok_or_else(|| {
                CliError::BadInput(format!("--object {n}: Table I's objects are 1–5"))
            })?;
            (o.object, o.sides.map(|s| s * 100.0))
        }
        (None, Some((flag, s))) => (0, parse_sides(flag, s)?),
        _ => {
            return Err(CliError::BadInput(
                "name the object: --object N (Table I) or --sides-cm \"t12,t23,t31\"".into(),
            ));
        }
    };
    let triangle = ContactTriangle::from_sides(
        sides_cm[0] / 100.0,
        sides_cm[1] / 100.0,
        sides_cm[2] / 100.0,
    )
    .map_err(|e| CliError::BadInput(format!("{sides_flag}: {e}")))?;
    super::limits::check_waypoints(args.waypoints)?;
    let planner = args.planner.kind()?;
    if args.controller.is_none() && args.planner.planner != super::planner::PlannerName::Greedy {
        return Err(CliError::BadInput(
            "--planner chooses the steps of --controller's Table I run: give --controller".into(),
        ));
    }
    let learned = match args.controller {
        Some(c) => load_learned(c, &args.map)?,
        None => None,
    };
    args.planner.check_map(learned.as_ref())?;
    let plant = super::plant::with_plant_file(
        experiments::Plant::with_rule(args.rule),
        "--plant",
        args.plant.as_deref(),
        learned.as_ref().map_or(3, TransitionMap::actuators),
    )?;
    let plant_hand = plant.model.spec().name.clone();
    let run = args.controller.map(|_| {
        super::map::run_info(&learned, &plant, args.plant.as_deref()).planned(args.planner.planner)
    });
    let params = TableOneParams {
        waypoints: args.waypoints,
        seed: args.seed,
        ..TableOneParams::default()
    };
    let (start, setup, waypoints) =
        experiments::table_one_setup(&triangle, object, &plant, &params).map_err(|e| {
            // Sides under 1 cm are far smaller than anything the Model O holds: most likely
            // metres given where centimetres are asked for.
            let hint = if object == 0 && sides_cm.iter().all(|s| *s < 1.0) {
                " (--sides-cm is in centimetres: the writing object is 7.5,8,7.8)"
            } else {
                ""
            };
            CliError::BadInput(format!(
                "the {plant_hand} cannot form a grasp of T = {sides_cm:?} cm under the {} rule: \
             {e}{hint}",
                args.rule.name()
            ))
        })?;
    let pom = setup.sim.borrow().pom;
    let clock = Instant::now();
    let set = reachable_set(
        &start,
        &pom,
        &setup.start,
        &WorkspaceParams {
            spacing: args.spacing_mm / 1000.0,
            region_radius: params.radius + 2e-3,
            ..WorkspaceParams::default()
        },
    )
    .map_err(|e| CliError::BadInput(format!("--spacing-mm: {e}")))?;
    let fill_seconds = clock.elapsed().as_secs_f64();
    let inside: Vec<bool> = waypoints
        .iter()
        .map(|w| set.contains(w, params.tolerance))
        .collect();
    // With a controller: Table I's 300-iteration protocol on the same waypoints, judged against
    // the same reachable set.
    let (completed_300, missed_inside) = match args.controller {
        None => (None, None),
        Some(_) => {
            let map = learned
                .as_ref()
                .map_or(experiments::MapKind::Exact, experiments::MapKind::Learned);
            let control = params
                .control
                .tolerance(params.tolerance)
                .max_iterations(300);
            let run = experiments::table_one_run_with(
                &setup,
                &start,
                &plant,
                map,
                &planner,
                &waypoints,
                control,
                &mut (),
            )
            .map_err(|e| CliError::Failed(e.to_string()))?;
            let missed = run
                .outcomes
                .iter()
                .zip(&inside)
                .filter(|(o, inside)| **inside && !o.reached())
                .count();
            let completed = run.completed;
            (Some(completed), Some(missed))
        }
    };
    let report = WorkspaceReport {
        rule: args.rule,
        run,
        plant_hand,
        plant_file: args.plant.as_ref().map(|p| p.display().to_string()),
        sides: triangle.sides(),
        object,
        spacing: args.spacing_mm / 1000.0,
        expanded: set.expanded,
        reached: set.poms.len(),
        truncated: set.truncated,
        sphere_fraction: set.fraction_of_ball(
            &setup.start,
            params.radius,
            params.tolerance,
            4000,
            args.seed,
        ),
        waypoints_inside: inside.iter().filter(|i| **i).count(),
        waypoints: waypoints.len(),
        completed_300,
        missed_inside,
        fill_seconds,
        start: [setup.start.x, setup.start.y, setup.start.z],
        poms: set.poms.iter().map(|p| [p.x, p.y, p.z]).collect(),
    };
    print_report(&report);
    if let Some(path) = &args.plot {
        crate::plot::draw_workspace(&set, &waypoints, &inside, params.radius, path)
            .map_err(|e| CliError::Failed(e.to_string()))?;
    }
    if let Some(path) = &args.json {
        let text =
            serde_json::to_string_pretty(&report).map_err(|e| CliError::Failed(e.to_string()))?;
        crate::demo::write_atomically(path, text.as_bytes())
            .map_err(|e| CliError::Failed(e.to_string()))?;
    }
    Ok(())
}

fn print_report(r: &WorkspaceReport) {
    println!("rule: {}", r.rule);
    if let Some(file) = &r.plant_file {
        println!("plant: {} ({file})", r.plant_hand);
    }
    println!(
        "T: {:.1}, {:.1}, {:.1} cm (object {})",
        r.sides[0] * 100.0,
        r.sides[1] * 100.0,
        r.sides[2] * 100.0,
        if r.object == 0 {
            "custom".to_owned()
        } else {
            r.object.to_string()
        }
    );
    println!(
        "flood fill: {} nodes expanded, {} POMs reached, lattice {:.2} mm{}, {:.2} s",
        r.expanded,
        r.reached,
        r.spacing * 1000.0,
        if r.truncated {
            " (stopped at the node limit)"
        } else {
            ""
        },
        r.fill_seconds
    );
    println!(
        "Table I's sphere (2.5 cm) within 1 mm of a reachable POM: {:.1} %",
        r.sphere_fraction * 100.0
    );
    println!(
        "waypoints inside the reachable set: {}/{}",
        r.waypoints_inside, r.waypoints
    );
    if let (Some(c), Some(m)) = (r.completed_300, r.missed_inside) {
        println!("completed in 300 iterations: {c}/{}", r.waypoints);
        println!("reachable waypoints the controller missed: {m}");
    }
}
