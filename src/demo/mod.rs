//! The end-to-end demo (`dexmanip demo`): collect → train → Table I → letters → report.
//!
//! [`run`] collects action–reaction pairs from the energy model of the Model O, cross-validates
//! and trains the learned map (a random forest), runs the paper's experiments in simulation with
//! the learned map and with the energy model's exact map — Table I, letters A–E, "TROS", the
//! letter C under contact changes and a random-waypoint run — writes A–E with the learned map
//! through the four rendered cameras of [`crate::vision`], and writes the dataset, the model,
//! `results.json`, the plots (PNG and SVG) and `report.md` into one directory. The report and the
//! plots are drawn from [`DemoResults`] alone, the value written as `results.json`.
//!
//! # Example
//! ```no_run
//! use dexmanip::demo::{self, DemoParams};
//! let results = demo::run(&DemoParams::quick(), "dexmanip-out".as_ref(), &mut ())?;
//! let paper = &results.runs[0];
//! println!("Table I, object 1: {} waypoints", paper.table_one.learned[0].completed_300);
//! # Ok::<(), dexmanip::demo::DemoError>(())
//! ```

mod error;
mod files;
mod params;
mod pipeline;
mod plots;
mod report;
mod results;

pub use error::{DemoError, Result};
pub use files::{prepare_out_dir, save_atomically, write_atomically};
pub use params::DemoParams;
pub use pipeline::{
    ALPHABET, DemoObserver, FILES, LETTERS, RULE_FILES, WORD, files, run, write_results,
};
pub use plots::{FIGURES, draw_all, figure_stem};
pub use report::{num, render, table_cell};
pub use results::{
    DemoResults, Letters, PAPER_R2, RandomRun, RuleRun, StageTime, TableOne, VisionLetters,
    WaypointRun,
};
