//! `dexmanip report LOG`: a run log as the demo's tables and plots — per letter (or per goal
//! segment) the waypoints reached, the waypoint errors, the time, the travelled distance and the
//! point-to-point length; and the run's loop figures (late iterations, the runner's own time).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Duration;

use nalgebra::Point3;
use pom_control::score::{LetterResult, WaypointRun, score_letter};
use serde::Serialize;

use pom_control::{ModeCounts, TerminationKind};

use crate::log::{Goal, Iteration, LogDamage, LogError, RunEvent, RunLog};

/// What a log says of a run, in SI units.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunReport {
    /// The task's kind.
    pub task: String,
    /// How the run ended (`None`: the log has no end record).
    pub end: Option<String>,
    /// One row per scored segment (a letter, `waypoints`, `random`) that was started, as the
    /// letter table; `time` is the wall time less the twin's simulation time.
    pub segments: Vec<LetterResult>,
    /// Segments the run ended before starting.
    pub not_started: Vec<String>,
    /// Loop figures.
    pub loop_figures: LoopFigures,
    /// Where the log is damaged, when it is ([`RunReport::read`]): the report covers the records
    /// before this line only. `None` for a whole log.
    pub log_cut: Option<LogDamage>,
}

/// Why a log gives no report.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ReportError {
    /// The log cannot be read (its header is damaged, it is not a run log, I/O).
    #[error(transparent)]
    Log(#[from] LogError),
    /// The log has no iterations: the run ended before its first one (a dry run, a refused
    /// start-up, a grasp that was not formed), or the log is cut before it.
    #[error(
        "{}: no iterations to report: {}; no table, plot or JSON written",
        path.display(),
        match (end, cut) {
            (Some(end), _) => format!("the run ended before its first iteration ({end})"),
            (None, Some(cut)) => cut.to_string(),
            (None, None) => "the log has no end record (the run was killed before its first \
                             iteration)".to_owned(),
        }
    )]
    NoIterations {
        /// The log.
        path: PathBuf,
        /// How the run ended, from the log's end record.
        end: Option<String>,
        /// Where the log is damaged, if it is.
        cut: Option<LogDamage>,
    },
}

/// The loop's timing, from the iterations' records.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LoopFigures {
    /// Iterations with a command (iteration ≥ 1).
    pub iterations: usize,
    /// Of those, late ones.
    pub late: usize,
    /// Their fraction.
    pub late_fraction: f64,
    /// The iterations' own time (map, bus, tracking, runner), median and 99th percentile, s.
    pub work_median_s: f64,
    /// 99th percentile of the same, s.
    pub work_p99_s: f64,
    /// The twin's simulation time per iteration, median, s (0 on a physical hand).
    pub sim_median_s: f64,
    /// The runner's own overhead per iteration beyond the bus and the vision (work − bus −
    /// tracking; the map's query counts as overhead), median, s.
    pub overhead_median_s: f64,
    /// 99th percentile of the same, s.
    pub overhead_p99_s: f64,
    /// Of the iterations with a command, how many were of each manipulation mode (as logged).
    pub modes: ModeCounts,
    /// Of the iterations with a command, those logged without a mode (a log written before the
    /// runner classified iterations).
    pub unclassified: usize,
}

fn percentile(v: &mut [f64], q: f64) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    let k = ((v.len() - 1) as f64 * q).round() as usize;
    v[k.min(v.len() - 1)]
}

/// The goals of a log: the `goals` event, with the positions a contact change moved.
fn goals(log: &RunLog) -> Vec<Goal> {
    let mut goals: Vec<Goal> = Vec::new();
    for e in log.events() {
        match &e.event {
            RunEvent::Goals(g) => goals.clone_from(g),
            RunEvent::ContactChanged { goals: moved, .. } => {
                let from = goals.len().saturating_sub(moved.len());
                for (g, m) in goals[from..].iter_mut().zip(moved) {
                    g.clone_from(m);
                }
            }
            _ => {}
        }
    }
    goals
}

impl RunReport {
    /// Reads the log at `path` up to its first damaged line ([`RunLog::read_to_damage`]) and
    /// reports it; the report's [`log_cut`](RunReport::log_cut) says where the log is damaged.
    ///
    /// # Errors
    /// [`ReportError::Log`] for a log whose header cannot be read, [`ReportError::NoIterations`]
    /// for a log without a single iteration (nothing to tabulate or plot).
    pub fn read(path: &Path) -> Result<Self, ReportError> {
        let (log, cut) = RunLog::read_to_damage(path)?;
        if log.iterations().next().is_none() {
            return Err(ReportError::NoIterations {
                path: path.to_owned(),
                end: log.end().map(|e| e.reason.clone()),
                cut,
            });
        }
        let mut report = Self::of(&log);
        report.log_cut = cut;
        Ok(report)
    }

    /// The report of a log (read whole; [`log_cut`](RunReport::log_cut) is `None`).
    #[must_use]
    pub fn of(log: &RunLog) -> Self {
        let goals = goals(log);
        let ends: BTreeMap<usize, _> = log.waypoint_ends().map(|w| (w.goal, w)).collect();
        // Segments in order of first appearance, `return` goals left out.
        let mut order: Vec<String> = Vec::new();
        for g in &goals {
            if g.segment != "return" && !order.contains(&g.segment) {
                order.push(g.segment.clone());
            }
        }
        let mut by_goal: Vec<Vec<&Iteration>> = vec![Vec::new(); goals.len()];
        for it in log.iterations() {
            if let Some(v) = by_goal.get_mut(it.goal) {
                v.push(it);
            }
        }
        let mut segments = Vec::new();
        let mut not_started = Vec::new();
        for name in order {
            let idx: Vec<usize> = (0..goals.len())
                .filter(|&i| goals[i].segment == name)
                .collect();
            let targets: Vec<Point3<f64>> = idx
                .iter()
                .map(|&i| Point3::from(goals[i].position))
                .collect();
            let done: Vec<_> = idx.iter().filter_map(|i| ends.get(i)).collect();
            if done.is_empty() {
                // Never started (the run ended before): no row.
                not_started.push(name.clone());
                continue;
            }
            // Each ended goal's POMs in log order, its iteration 0 included (goals run in order,
            // so concatenating them per goal keeps the log's order), from one pass over the log.
            let paths: Vec<Vec<Point3<f64>>> = idx
                .iter()
                .filter(|i| ends.contains_key(i))
                .map(|&i| {
                    by_goal
                        .get(i)
                        .into_iter()
                        .flatten()
                        .map(|it| Point3::from(it.pom))
                        .collect()
                })
                .collect();
            let runs: Vec<WaypointRun<'_>> = paths
                .iter()
                .zip(&done)
                .map(|(path, w)| WaypointRun {
                    path,
                    reached: w.termination == TerminationKind::Reached,
                })
                .collect();
            let iters: Vec<&Iteration> = idx
                .iter()
                .flat_map(|&i| by_goal.get(i).into_iter().flatten().copied())
                .collect();
            // Wall time less the twin's simulation time (zero on a physical hand): what the
            // letter took at the loop's rate (`pom_control::score`).
            let sim: f64 = iters.iter().map(|it| it.sim_s).sum();
            let time = match (iters.first(), done.last()) {
                (Some(a), Some(b)) => (b.t - a.t - sim).max(0.0),
                _ => 0.0,
            };
            let time = Duration::try_from_secs_f64(time).unwrap_or(Duration::ZERO);
            let path: Vec<Point3<f64>> = paths.iter().flatten().copied().collect();
            let letter = name.chars().next().unwrap_or('?');
            // A log's points are finite (ε is computed from them) and its goals no fewer than
            // their ends; a log edited by hand that breaks either gives no row rather than a
            // wrong one.
            let Ok(score) = score_letter(&targets, &runs, time) else {
                not_started.push(name.clone());
                continue;
            };
            let mut row = LetterResult::from_score(letter, &score, &targets, &path);
            for (k, &i) in idx.iter().enumerate() {
                if goals[i].change_before {
                    row.changes.push(k.saturating_sub(1));
                    row.path_breaks
                        .push(iters.iter().filter(|it| it.goal < i).count());
                }
            }
            segments.push(row);
        }
        let stepped: Vec<_> = log.iterations().filter(|i| i.i > 0).collect();
        let late = stepped.iter().filter(|i| i.late).count();
        let mut modes = ModeCounts::default();
        for m in stepped.iter().filter_map(|i| i.mode) {
            modes.add(m);
        }
        let mut work: Vec<f64> = stepped.iter().map(|i| i.work_s).collect();
        let mut sim: Vec<f64> = stepped.iter().map(|i| i.sim_s).collect();
        let mut overhead: Vec<f64> = stepped
            .iter()
            .map(|i| (i.work_s - i.bus_s - i.track_s).max(0.0))
            .collect();
        let loop_figures = LoopFigures {
            iterations: stepped.len(),
            late,
            late_fraction: if stepped.is_empty() {
                0.0
            } else {
                late as f64 / stepped.len() as f64
            },
            work_median_s: percentile(&mut work.clone(), 0.5),
            work_p99_s: percentile(&mut work, 0.99),
            sim_median_s: percentile(&mut sim, 0.5),
            overhead_median_s: percentile(&mut overhead.clone(), 0.5),
            overhead_p99_s: percentile(&mut overhead, 0.99),
            modes,
            unclassified: stepped.len() - modes.total(),
        };
        Self {
            task: log.header.task.kind.clone(),
            end: log.end().map(|e| e.reason.clone()),
            segments,
            not_started,
            loop_figures,
            log_cut: None,
        }
    }
}
