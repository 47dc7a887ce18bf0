//! `dexmanip pairs LOG… --out real.bin [--lag N|auto]`: action–reaction pairs observed on a hand,
//! read from its run logs (`hand_runner::log::pairs`) at the cameras' lag (given, or estimated from
//! each log), written as a dataset marked observed (`underactuated_energy::Observed`) for
//! `dexmanip train --real` and `dexmanip refit`.

use std::path::{Path, PathBuf};

use hand_runner::log::pairs::{
    Lag, LogPairs, LogSource, SHARP_MARGIN, pairs_with_lag, same_source,
};
use underactuated_energy::dataset::TARGET_COUNT;
use underactuated_energy::{Observed, ObservedLog, Pairs, Provenance, ValidityRule};

use super::CliError;
use crate::output::{check_outputs, save_atomically};
use crate::run::RunLog;

/// Arguments of `dexmanip pairs`.
#[derive(Debug, clap::Args)]
pub struct PairsArgs {
    /// Run logs (`dexmanip run … --log`, `dexmanip run explore`), of one hand and rule.
    #[arg(required = true)]
    pub logs: Vec<PathBuf>,
    /// Where to write the pairs.
    #[arg(long)]
    pub out: PathBuf,
    /// Accept logs of different hands or rules in one file; a warning saying what differs is
    /// written into the pairs (and repeated by every `train --real` that reads them).
    #[arg(long)]
    pub allow_mixed: bool,
    /// How many frames (iterations of the log) the observations lag behind the steps that
    /// caused them: a whole number from 0 to 10 (the twin's `realistic` cameras: 2), or `auto`
    /// to estimate it from each log (the lag whose pairs a linear model of Ẋ from ȧ fits best;
    /// docs/transfer.md). Logs of a run on a camera with no latency pair at 0.
    #[arg(long, default_value = "auto", value_parser = parse_lag)]
    pub lag: Lag,
}

/// Parses `--lag`.
fn parse_lag(s: &str) -> Result<Lag, String> {
    s.parse()
        .map_err(|e: hand_runner::log::pairs::PairsError| e.to_string())
}

fn bad(e: impl std::fmt::Display) -> CliError {
    CliError::BadInput(e.to_string())
}

/// One log read and made pairs.
struct Read {
    path: PathBuf,
    source: LogSource,
    pairs: LogPairs,
    seconds: f64,
}

fn read(path: &Path, lag: Lag) -> Result<Read, CliError> {
    let (log, damage) = RunLog::read_to_damage(path).map_err(bad)?;
    if let Some(d) = damage {
        eprintln!("warning: {}: {d}", path.display());
    }
    let source = LogSource::of(&log.header);
    let made = pairs_with_lag(&log, lag).map_err(|e| bad(format!("{}: {e}", path.display())))?;
    if let Some(n) = made.actuators
        && n != TARGET_COUNT
    {
        return Err(bad(format!(
            "{}: steps of {n} actuators; pairs are of {TARGET_COUNT}-actuator hands (the Model \
             O's tendons)",
            path.display()
        )));
    }
    let mut times = log.iterations().map(|i| i.t);
    let first = times.next().unwrap_or(0.0);
    let seconds = times.last().map_or(0.0, |t| t - first);
    Ok(Read {
        path: path.to_owned(),
        source,
        pairs: made,
        seconds,
    })
}

fn rule_of(source: &LogSource, path: &Path) -> Result<ValidityRule, CliError> {
    let name = source.rule.as_deref().ok_or_else(|| {
        bad(format!(
            "{}: the log records no validity rule (neither the twin's nor the map's)",
            path.display()
        ))
    })?;
    super::args::parse_rule(name).map_err(|e| bad(format!("{}: {e}", path.display())))
}

/// The lag the pairs were made at, as the file's provenance records it: `lag 2 frames
/// (estimated)`, or each log's in order when they differ.
fn lag_text(lags: &[usize], lag: Lag) -> String {
    let how = match lag {
        Lag::Auto => "estimated",
        Lag::Fixed(_) => "given",
    };
    match lags {
        [first, rest @ ..] if rest.iter().all(|l| l == first) => {
            format!(
                "lag {first} frame{} ({how})",
                if *first == 1 { "" } else { "s" }
            )
        }
        _ => format!(
            "lags {} frames ({how} per log, in order)",
            lags.iter()
                .map(usize::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// Runs `dexmanip pairs`.
///
/// # Errors
/// [`CliError::BadInput`] (exit 2) for an unreadable log, logs of different hands or rules
/// (without `--allow-mixed`), steps of another actuator count, a log too short to estimate its
/// lag (`--lag auto`), a log with no usable pairs, or an output that is an input; nothing is
/// written then.
pub fn run(args: &PairsArgs) -> Result<(), CliError> {
    let inputs: Vec<(&str, &Path)> = args.logs.iter().map(|p| ("LOG", p.as_path())).collect();
    check_outputs(&inputs, &[("--out", &args.out)])?;
    let reads = args
        .logs
        .iter()
        .map(|p| read(p, args.lag))
        .collect::<Result<Vec<_>, _>>()?;
    let sources: Vec<LogSource> = reads.iter().map(|r| r.source.clone()).collect();
    let warning = match same_source(&sources) {
        Ok(()) => None,
        Err(e) if args.allow_mixed => {
            let w =
                format!("logs of different hands or rules mixed on purpose (--allow-mixed): {e}");
            eprintln!("WARNING: {w}");
            Some(w)
        }
        Err(e) => return Err(bad(format!("{e} (--allow-mixed to mix them)"))),
    };
    let rule = rule_of(&reads[0].source, &reads[0].path)?;
    let mut out = Pairs::new();
    let mut logs = Vec::new();
    for (k, r) in reads.iter().enumerate() {
        let p = &r.pairs;
        println!(
            "{}: {} pairs kept of {} steps ({}), over {:.1} s of run: {:.0} pairs a minute",
            r.path.display(),
            p.kept(),
            p.kept() + p.skipped.total(),
            p.skipped,
            r.seconds,
            if r.seconds > 0.0 {
                p.kept() as f64 * 60.0 / r.seconds
            } else {
                0.0
            }
        );
        match &p.estimate {
            Some(e) => {
                println!("{}: {e}, estimated from this log", r.path.display());
                if !e.is_sharp() {
                    eprintln!(
                        "warning: {}: the fit's peak at lag {} is flat: its R² ({:.3}) is {} \
                         above the next best lag's, less than the {SHARP_MARGIN} of a sharp \
                         peak. Either the steps change too little from one iteration to the \
                         next to tell the lag (a write run?), or a linear fit explains little of \
                         what the hand does with them (a low R²: backlash, friction, noise): \
                         estimate it on an explore run of the same cameras, or measure it, and \
                         give --lag",
                        r.path.display(),
                        e.lag,
                        e.r2(),
                        e.margin()
                            .map_or_else(|| "alone".to_owned(), |m| format!("{m:.4}"))
                    );
                }
            }
            None => println!(
                "{}: lag {} frame{} (--lag)",
                r.path.display(),
                p.lag,
                if p.lag == 1 { "" } else { "s" }
            ),
        }
        if p.kept() == 0 {
            return Err(bad(format!(
                "{}: no usable pairs ({} steps: {}); nothing written",
                r.path.display(),
                p.skipped.total(),
                p.skipped
            )));
        }
        rule_of(&r.source, &r.path)?;
        let group = u32::try_from(k).map_err(|_| bad("more than 2³² logs"))?;
        for (f, t) in p.features.iter().zip(&p.targets) {
            let t: [f64; TARGET_COUNT] = [t[0], t[1], t[2]];
            out.push(f, &t, group)
                .map_err(|e| bad(format!("{}: {e}", r.path.display())))?;
        }
        logs.push(ObservedLog {
            path: r.path.display().to_string(),
            hand: r.source.hand.clone(),
            rule: r
                .source
                .rule
                .as_deref()
                .and_then(|n| super::args::parse_rule(n).ok()),
            map: r.source.map.clone(),
            kept: p.kept() as u64,
            skipped: p.skipped.total() as u64,
        });
    }
    let lags: Vec<usize> = reads.iter().map(|r| r.pairs.lag).collect();
    if lags.iter().any(|l| *l != lags[0]) {
        eprintln!(
            "warning: the logs' lags differ ({}): logs of one hand and cameras should agree; \
             give --lag N to pair them all at one",
            lags.iter()
                .map(usize::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    let hand = if warning.is_some() {
        let mut hands: Vec<&str> = Vec::new();
        for s in &sources {
            if !hands.contains(&s.hand.as_str()) {
                hands.push(&s.hand);
            }
        }
        format!("observed: MIXED {}", hands.join("; "))
    } else {
        format!("observed: {}", sources[0].hand)
    };
    let hand = format!("{hand}; {}", lag_text(&lags, args.lag));
    let out = out
        .with_provenance(Some(Provenance { hand, rule }))
        .with_observed(Some(Observed { logs, warning }));
    save_atomically(&args.out, |p| out.save(p))?;
    println!(
        "{} observed pairs ({} rule) written to {}",
        out.len(),
        rule.name(),
        args.out.display()
    );
    Ok(())
}
