//! The pipeline: collect → cross-validate → train → Table I → letters → plots → report.

use std::path::Path;
use std::time::Instant;

use forest::ForestParams;
use nalgebra::Point3;
use pom_control::experiments::{
    self, CONTACT_CHANGES, LetterResult, MapKind, PAPER_LETTERS, PlannerKind, Plant, TABLE_ONE,
    TableOneParams, WRITING_OBJECT, WRITING_POM_HEIGHT, WritingParams,
};
use pom_control::{
    ControlObserver, FeasibilityModel, FeasibilityParams, GraphParams, LearnedMap, MpcParams,
    Outcome,
};
use underactuated_energy::{CollectParams, GraspSettings, HandModel, ValidityRule};

use super::error::{DemoError, Result};
use super::files::{prepare_out_dir, save_atomically, write_atomically};
use super::params::DemoParams;
use super::results::{
    DemoResults, Letters, PAPER_R2, PlannerRun, RandomRun, RuleRun, StageTime, TableOne,
    VisionLetters, WaypointRun,
};
use super::{plots, report};

/// The letters of the handwriting task (Fig. 5).
pub const LETTERS: &str = "ABCDE";
/// The word of Fig. 1.
pub const WORD: &str = "TROS";

/// Watches the demo's stages; every method has a no-op default (the command line draws progress
/// bars, a test ignores them).
pub trait DemoObserver {
    /// A stage starts; `steps` is its length when it is known.
    fn stage_started(&mut self, _stage: &str, _steps: Option<usize>) {}
    /// `done` steps of the present stage are done.
    fn stage_progress(&mut self, _done: usize, _message: &str) {}
    /// The present stage ended after `seconds`.
    fn stage_finished(&mut self, _stage: &str, _seconds: f64) {}
}

/// `()` ignores everything: `demo::run(&params, out, &mut ())`.
impl DemoObserver for () {}

/// The files of a demo run that do not depend on the rules, relative to the output directory.
pub const FILES: [&str; 2] = ["results.json", "report.md"];

/// The files of each rule's run, with `{rule}` for the rule's name (`paper`, `physical`).
pub const RULE_FILES: [&str; 3] = ["pairs-{rule}.bin", "pairs-{rule}.csv", "map-{rule}.bin"];

/// Every file a demo run with `params` writes (the plots aside), relative to the output directory.
#[must_use]
pub fn files(params: &DemoParams) -> Vec<String> {
    let mut out: Vec<String> = FILES.iter().map(|f| (*f).to_owned()).collect();
    for rule in params.rules() {
        for f in RULE_FILES {
            out.push(f.replace("{rule}", rule.name()));
        }
    }
    out
}

/// The letters of the alphabet run.
pub const ALPHABET: &str = "ABCDEFGHIJKLMNOPQRSTUVWXYZ";

struct Stages<'a, O: DemoObserver> {
    observer: &'a mut O,
    times: Vec<StageTime>,
}

impl<O: DemoObserver> Stages<'_, O> {
    fn run<T>(
        &mut self,
        stage: &str,
        steps: Option<usize>,
        f: impl FnOnce(&mut dyn FnMut(usize, &str)) -> Result<T>,
    ) -> Result<T> {
        self.observer.stage_started(stage, steps);
        let start = Instant::now();
        let observer = &mut *self.observer;
        let value = f(&mut |done, message| observer.stage_progress(done, message))?;
        let seconds = start.elapsed().as_secs_f64();
        self.observer.stage_finished(stage, seconds);
        self.times.push(StageTime {
            stage: stage.to_owned(),
            seconds,
        });
        Ok(value)
    }
}

/// Counts the trees a forest fit has grown ([`forest::Observe`] is called from rayon's workers).
#[derive(Default)]
struct TreeCount(std::sync::atomic::AtomicUsize);

impl forest::Observe for TreeCount {
    fn tree_finished(&self, _done: usize, _n_trees: usize) {
        self.0.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    }
}

/// Runs `work` (a forest fit or cross-validation observed by the counter it is given) on a
/// scoped thread while this thread ticks the stage with the trees grown so far, every 100 ms
/// and once at the end: the stage's ticks are not thread-safe, the forest's observer must be.
fn with_tree_ticks<T: Send>(
    tick: &mut dyn FnMut(usize, &str),
    message: &str,
    work: impl FnOnce(&TreeCount) -> T + Send,
) -> T {
    let count = &TreeCount::default();
    let trees = |c: &TreeCount| c.0.load(std::sync::atomic::Ordering::Relaxed);
    std::thread::scope(|s| {
        let me = std::thread::current();
        let worker = s.spawn(move || {
            let value = work(count);
            me.unpark();
            value
        });
        while !worker.is_finished() {
            tick(trees(count), message);
            std::thread::park_timeout(std::time::Duration::from_millis(100));
        }
        tick(trees(count), message);
        worker
            .join()
            .unwrap_or_else(|panic| std::panic::resume_unwind(panic))
    })
}

struct CollectTicks<'a>(&'a mut dyn FnMut(usize, &str));

impl underactuated_energy::Observer for CollectTicks<'_> {
    fn progress(&mut self, triangles_done: usize, pairs_done: usize) {
        (self.0)(triangles_done, &format!("{pairs_done} pairs"));
    }
}

/// Runs the whole demo with `params`, writing into `out` (created if needed): for each rule the
/// dataset (`pairs-{rule}.bin`, `pairs-{rule}.csv`) and the learned map (`map-{rule}.bin`), then
/// `results.json`, `report.md` and the plots under `plots/`. Every file is written through a temporary sibling and a rename.
///
/// # Errors
/// [`DemoError::InvalidParameter`] and [`DemoError::OutDir`] before anything runs; the crates'
/// errors and [`DemoError::Io`] / [`DemoError::Plot`] while running.
pub fn run(
    params: &DemoParams,
    out: &Path,
    observer: &mut impl DemoObserver,
) -> Result<DemoResults> {
    params.validate()?;
    prepare_out_dir(out)?;
    crate::plot::register_font()?;
    let mut stages = Stages {
        observer,
        times: Vec::new(),
    };
    let mut runs = Vec::new();
    for (i, rule) in params.rules().into_iter().enumerate() {
        // The camera run uses the first rule's map (paper's, unless `--rule physical`).
        let vision = if i == 0 { params.vision.as_str() } else { "" };
        runs.push(rule_run(&mut stages, params, rule, vision, out)?);
    }
    let mut results = DemoResults {
        params: params.clone(),
        runs,
        paper_r2: PAPER_R2,
        paper_table_one: TABLE_ONE.to_vec(),
        paper_letters: PAPER_LETTERS.to_vec(),
        stages: Vec::new(),
    };
    let plots_dir = out.join("plots");
    let figures = plots::FIGURES.len() * results.runs.len();
    stages.run("plots", Some(figures), |tick| {
        plots::draw_all(&results, &plots_dir, tick)
    })?;
    results.stages = stages.times;
    write_results(&results, out)?;
    Ok(results)
}

/// The pipeline under one rule: collect, write, cross-validate, train, write the map, Table I,
/// the letters, the letters of `vision` through the cameras and the random-waypoint run, each map
/// against a plant under the same rule.
fn rule_run<O: DemoObserver>(
    stages: &mut Stages<'_, O>,
    params: &DemoParams,
    rule: ValidityRule,
    vision: &str,
    out: &Path,
) -> Result<RuleRun> {
    let name = rule.name();
    let model = HandModel::model_o();
    let collect = CollectParams::new()
        .pairs(params.pairs)
        .triangles(params.triangles)
        .seed(params.seed)
        .settings(GraspSettings::with_rule(rule));
    let (pairs, collection) = stages.run(
        &format!("{name}: collect pairs"),
        Some(params.triangles),
        |tick| {
            Ok(underactuated_energy::collect(
                &model,
                &collect,
                &mut CollectTicks(tick),
            )?)
        },
    )?;
    stages.run(&format!("{name}: write dataset"), Some(2), |tick| {
        let bin = format!("pairs-{name}.bin");
        save_atomically(&out.join(&bin), |p| pairs.save(p).map_err(|e| io(p, e)))?;
        tick(1, &bin);
        let csv = format!("pairs-{name}.csv");
        save_atomically(&out.join(&csv), |p| pairs.to_csv(p).map_err(|e| io(p, e)))?;
        tick(2, &csv);
        Ok(())
    })?;
    let forest = ForestParams::paper()
        .n_trees(params.trees)
        .max_depth(Some(params.depth))
        .seed(params.seed);
    let r2 = if params.folds > 0 {
        let label = format!("{name}: {}-fold cross-validation", params.folds);
        let trees = params.folds * params.trees;
        Some(stages.run(&label, Some(trees), |tick| {
            let message = format!(
                "trees: {} forests of {} on {} pairs each",
                params.folds,
                params.trees,
                pairs.len() - pairs.len() / params.folds
            );
            Ok(with_tree_ticks(tick, &message, |count| {
                LearnedMap::cross_validate_observed(
                    pairs.feature_matrix().to_vec(),
                    pairs.target_matrix().to_vec(),
                    &forest,
                    params.folds,
                    params.seed,
                    count,
                )
            })?)
        })?)
    } else {
        None
    };
    let map = stages.run(
        &format!("{name}: train the forest"),
        Some(params.trees),
        |tick| {
            let message = format!("trees on {} pairs", pairs.len());
            Ok(with_tree_ticks(tick, &message, |count| {
                LearnedMap::train_on_pairs_observed(&pairs, &forest, count)
            })?)
        },
    )?;
    // The feasibility model beside the map, in its file (what `dexmanip train` does).
    let (map, feasibility) = if pairs.rejected_steps().is_some() {
        let feasibility = FeasibilityParams::new().seed(params.seed);
        let model = stages.run(
            &format!("{name}: train the feasibility model"),
            Some(feasibility.tree_count()),
            |tick| {
                let message = format!("trees on {} steps", pairs.len());
                Ok(with_tree_ticks(tick, &message, |count| {
                    FeasibilityModel::train_observed(&pairs, &feasibility, count)
                })?)
            },
        )?;
        let report = model.report().clone();
        (map.with_feasibility(model), Some(report))
    } else {
        (map, None)
    };
    stages.run(&format!("{name}: write model"), None, |_| {
        save_atomically(&out.join(format!("map-{name}.bin")), |p| {
            map.save(p).map_err(|e| io(p, e))
        })
    })?;
    drop(pairs);

    let plant = Plant::with_rule(rule);
    let table = TableOneParams {
        waypoints: params.waypoints,
        seed: params.seed + 1,
        reachable: params
            .reachable
            .then(pom_control::workspace::WorkspaceParams::default),
        ..TableOneParams::default()
    };
    let (learned_rows, model_rows) = stages.run(
        &format!("{name}: Table I, learned and model maps"),
        Some(TABLE_ONE.len()),
        |tick| {
            // The objects run in parallel; the bar moves when all are done.
            let mut rows = experiments::table_one_maps(
                &plant,
                &[MapKind::Learned(&map), MapKind::Exact],
                &table,
                &|_| {},
            )?;
            tick(TABLE_ONE.len(), "5 objects");
            let model = rows.pop().unwrap_or_default();
            let learned = rows.pop().unwrap_or_default();
            Ok((learned, model))
        },
    )?;
    let learned = letters_stage(
        stages,
        &format!("{name}: letters, learned map"),
        &plant,
        MapKind::Learned(&map),
        PlannerKind::Greedy,
    )?;
    let model = letters_stage(
        stages,
        &format!("{name}: letters, model map"),
        &plant,
        MapKind::Exact,
        PlannerKind::Greedy,
    )?;
    // The planners beside greedy: MPC over the learned map and its feasibility model, and the
    // graph planner's oracle bound over the plant (docs/planning.md).
    let mpc = if map.feasibility().is_some() {
        Some(letters_stage(
            stages,
            &format!("{name}: letters, learned map, mpc"),
            &plant,
            MapKind::Learned(&map),
            PlannerKind::Mpc(MpcParams::new()),
        )?)
    } else {
        None
    };
    let graph = letters_stage(
        stages,
        &format!("{name}: letters, graph planner (oracle)"),
        &plant,
        MapKind::Exact,
        PlannerKind::Graph(GraphParams::new()),
    )?;
    let vision = if vision.is_empty() {
        None
    } else {
        let seed = params.seed + 1;
        let rows = stages.run(
            &format!("{name}: letters through the cameras, learned map"),
            Some(vision.len()),
            |tick| {
                crate::vision::write_text_vision_observed(
                    vision,
                    &plant,
                    Some(&map),
                    &WritingParams::default(),
                    seed,
                    &mut |k, row| tick(k + 1, &row.letter.to_string()),
                )
                .map_err(DemoError::from)
            },
        )?;
        Some((seed, rows))
    };
    let random_run = stages.run(
        &format!("{name}: random-waypoint run"),
        Some(params.random_run),
        |tick| random_waypoint_run(&plant, &map, &table, params.random_run, tick),
    )?;
    let (mut learned, mut model, mut mpc, mut graph) = (learned, model, mpc, graph);
    if let Some(wp) = &table.reachable {
        stages.run(
            &format!("{name}: reachable bounds of the letters"),
            None,
            |_| {
                let set = experiments::writing_reachable_set(&plant, wp)?;
                let d = WritingParams::default().tolerance;
                let planned = mpc.iter_mut().chain([&mut graph]);
                for w in [&mut learned, &mut model].into_iter().chain(planned) {
                    for l in w
                        .letters
                        .iter_mut()
                        .chain(&mut w.tros)
                        .chain(&mut w.alphabet)
                    {
                        l.count_reachable(&set, d);
                    }
                }
                Ok(())
            },
        )?;
    }
    // The ideal tracker's rows are the letters stage's: the same letter, map and plant.
    let vision = vision.map(|(seed, rows)| {
        let ideal = rows
            .iter()
            .filter_map(|v| {
                learned
                    .letters
                    .iter()
                    .chain(&learned.alphabet)
                    .find(|l| l.letter == v.letter)
                    .cloned()
            })
            .collect();
        VisionLetters {
            seed,
            vision: rows,
            ideal,
        }
    });
    let mut planners = vec![learned.planned("greedy", "learned")];
    planners.extend(mpc.map(|w| w.planned("mpc", "learned")));
    planners.push(model.planned("greedy", "model"));
    planners.push(graph.planned("graph", "model"));
    let pair = |l: Vec<LetterResult>, m: Vec<LetterResult>| Letters {
        learned: l,
        model: m,
    };
    Ok(RuleRun {
        rule,
        collection,
        r2,
        feasibility,
        table_one: TableOne {
            learned: learned_rows,
            model: model_rows,
        },
        letters: pair(learned.letters, model.letters),
        tros: pair(learned.tros, model.tros),
        alphabet: pair(learned.alphabet, model.alphabet),
        contact_change: pair(vec![learned.changed], vec![model.changed]),
        random_run,
        vision,
        planners,
    })
}

/// What one map wrote.
struct Written {
    letters: Vec<LetterResult>,
    tros: Vec<LetterResult>,
    alphabet: Vec<LetterResult>,
    changed: LetterResult,
    figure_seven: Vec<LetterResult>,
}

impl Written {
    /// The same as a planner's row of the results.
    fn planned(&self, planner: &str, map: &str) -> PlannerRun {
        PlannerRun {
            planner: planner.to_owned(),
            map: map.to_owned(),
            letters: self.letters.clone(),
            tros: self.tros.clone(),
            alphabet: self.alphabet.clone(),
            contact_change: self.changed.clone(),
            figure_seven: self.figure_seven.clone(),
        }
    }
}

/// A–E, TROS, the alphabet and the contact-change C with one map.
fn letters_stage<O: DemoObserver>(
    stages: &mut Stages<'_, O>,
    name: &str,
    plant: &Plant,
    c: MapKind<'_>,
    planner: PlannerKind,
) -> Result<Written> {
    let writing = WritingParams {
        planner,
        ..WritingParams::default()
    };
    let object =
        experiments::triangle(WRITING_OBJECT).map_err(experiments::ExperimentError::from)?;
    let count = LETTERS.len() + WORD.len() + ALPHABET.len() + 1 + CONTACT_CHANGES.len();
    stages.run(name, Some(count), |tick| {
        let mut done = 0;
        let mut word = |text: &str| -> Result<Vec<LetterResult>> {
            let mut out = Vec::with_capacity(text.len());
            for ch in text.chars() {
                out.push(experiments::write_letter(
                    ch,
                    &object,
                    WRITING_POM_HEIGHT,
                    plant,
                    c,
                    &writing,
                    &mut (),
                )?);
                done += 1;
                tick(done, &ch.to_string());
            }
            Ok(out)
        };
        let letters = word(LETTERS)?;
        let tros = word(WORD)?;
        let alphabet = word(ALPHABET)?;
        let changed = experiments::contact_change_c(plant, c, &writing, &mut ())?;
        tick(count - CONTACT_CHANGES.len(), "C, contacts changing");
        let figure_seven = experiments::letter_c_on_each_object(plant, c, &writing)?;
        tick(count, "C on the large, medium and small objects");
        Ok(Written {
            letters,
            tros,
            alphabet,
            changed,
            figure_seven,
        })
    })
}

/// Writes `results.json` and `report.md` (rendered from the same value) into `out`.
///
/// # Errors
/// [`DemoError::Io`] when a write fails.
pub fn write_results(results: &DemoResults, out: &Path) -> Result<()> {
    let json =
        serde_json::to_string_pretty(results).map_err(|e| io(&out.join("results.json"), e))?;
    write_atomically(&out.join("results.json"), json.as_bytes())?;
    write_atomically(&out.join("report.md"), report::render(results).as_bytes())
}

fn io(path: &Path, e: impl std::fmt::Display) -> DemoError {
    DemoError::Io {
        path: path.to_path_buf(),
        reason: e.to_string(),
    }
}

/// Each waypoint's POM path.
#[derive(Debug, Default)]
struct Paths {
    current: Vec<[f64; 3]>,
    done: Vec<Vec<[f64; 3]>>,
}

impl ControlObserver for Paths {
    fn on_pom(&mut self, _iteration: usize, pom: &Point3<f64>, _error: f64) {
        self.current.push([pom.x, pom.y, pom.z]);
    }
    fn on_outcome(&mut self, _goal: &Point3<f64>, _outcome: &Outcome) {
        self.done.push(std::mem::take(&mut self.current));
    }
}

/// The first `n` Table I waypoints of object 1 with the learned map, under the Table I rules
/// ([`experiments::table_one_run`] with a budget of 300), with every path, and with `reachable`
/// the goals inside the reachable set of the start grasp.
fn random_waypoint_run(
    plant: &Plant,
    map: &LearnedMap,
    table: &TableOneParams,
    n: usize,
    tick: &mut dyn FnMut(usize, &str),
) -> Result<RandomRun> {
    let object = &TABLE_ONE[0];
    let triangle = object
        .triangle()
        .map_err(experiments::ExperimentError::from)?;
    let (start, setup, waypoints) =
        experiments::table_one_setup(&triangle, object.object, plant, table)?;
    let goals = &waypoints[..n.min(waypoints.len())];
    let control = table.control.tolerance(table.tolerance).max_iterations(300);
    let mut paths = Paths::default();
    let run = experiments::table_one_run(
        &setup,
        &start,
        plant,
        MapKind::Learned(map),
        goals,
        control,
        &mut paths,
    )?;
    tick(goals.len(), &format!("{} reached", run.completed));
    let runs = goals
        .iter()
        .zip(&run.outcomes)
        .zip(paths.done)
        .map(|((goal, o), path)| WaypointRun {
            goal: [goal.x, goal.y, goal.z],
            path,
            reached: o.reached(),
            iterations: o.iterations,
            error: finite_or(o.error, -1.0),
            termination: o.termination.to_string(),
        })
        .collect();
    let reachable = match &table.reachable {
        None => None,
        Some(wp) => {
            let (inside, _) = experiments::table_one_reachable(&setup, &start, goals, table, wp)?;
            Some(inside.iter().filter(|i| **i).count())
        }
    };
    Ok(RandomRun {
        object: object.object,
        start: [setup.start.x, setup.start.y, setup.start.z],
        radius: table.radius,
        runs,
        reachable,
    })
}

/// `x` if finite, else `fallback` (JSON has no infinity).
fn finite_or(x: f64, fallback: f64) -> f64 {
    if x.is_finite() { x } else { fallback }
}
