//! Progress bars for forest fits and cross-validations: on stderr only, and drawn only when
//! stderr is a terminal and the command was not asked to be quiet (as `dexmanip collect`'s).

use std::io::IsTerminal;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// A bar counting grown trees, as a [`forest::Observe`]r (indicatif's bars are thread-safe,
/// so rayon's workers tick it directly).
#[derive(Debug)]
pub(crate) struct TreeBar(ProgressBar);

impl TreeBar {
    /// A bar of `trees` trees labelled `what`, hidden when `quiet` or when stderr is not a
    /// terminal.
    pub(crate) fn new(quiet: bool, trees: usize, what: &str) -> Self {
        let bar = if quiet || !std::io::stderr().is_terminal() {
            ProgressBar::hidden()
        } else {
            ProgressBar::with_draw_target(Some(trees as u64), ProgressDrawTarget::stderr())
        };
        if let Ok(style) = ProgressStyle::with_template(
            "{prefix} {bar:40} {pos}/{len} trees {msg} [{elapsed_precise}]",
        ) {
            bar.set_style(style);
        }
        bar.set_prefix(what.to_owned());
        Self(bar)
    }

    /// Removes the bar from the terminal.
    pub(crate) fn finish(&self) {
        self.0.finish_and_clear();
    }
}

impl forest::Observe for TreeBar {
    fn tree_finished(&self, _done: usize, _n_trees: usize) {
        self.0.inc(1);
    }

    fn fold_started(&self, fold: usize, k: usize) {
        self.0.set_message(format!("(fold {} of {k})", fold + 1));
    }
}
