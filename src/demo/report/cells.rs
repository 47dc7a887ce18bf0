//! The report's cells: numbers without negative zero or NaN, Table I's "completed/travelled",
//! percentages, lengths in cm and mm, and the link that embeds a figure.

use std::fmt::Write as _;

use crate::demo::plots::{FIGURES, figure_stem};

/// `x` with `digits` decimals; `-0.00` prints as `0.00` and a non-finite value as `—`.
#[must_use]
pub fn num(x: f64, digits: usize) -> String {
    if !x.is_finite() {
        return "—".into();
    }
    let text = format!("{x:.digits$}");
    if text.starts_with('-') && text[1..].chars().all(|c| c == '0' || c == '.') {
        text[1..].to_owned()
    } else {
        text
    }
}

/// A Table I cell: "completed/travelled (cm)", as the paper prints it, from the travelled
/// distance in m.
#[must_use]
pub fn table_cell(completed: usize, traveled: f64) -> String {
    format!("{completed}/{}", num(traveled * 100.0, 1))
}

/// A count, or `—` for none.
pub(super) fn opt(n: Option<usize>) -> String {
    n.map_or_else(|| "—".to_owned(), |n| n.to_string())
}

/// `n` as a percentage of `of`, one decimal (of 0: of 1).
pub(super) fn pct(n: usize, of: usize) -> String {
    num(100.0 * n as f64 / of.max(1) as f64, 1)
}

/// Embeds figure `stem` of the rule named `rule`, with its caption and a link to its SVG.
pub(super) fn figure(out: &mut String, stem: &str, rule: &str) {
    let caption = FIGURES
        .iter()
        .find(|(s, _)| *s == stem)
        .map_or("", |(_, c)| c);
    let file = figure_stem(stem, rule);
    let _ = writeln!(
        out,
        "\n![{caption}](plots/{file}.png)\n\n*{caption}; {rule} rule* ([SVG](plots/{file}.svg))\n"
    );
}

/// A length in m as cm with two decimals.
pub(super) fn cm(m: f64) -> String {
    num(m * 100.0, 2)
}

/// A length in m as mm with two decimals.
pub(super) fn mm(m: f64) -> String {
    num(m * 1000.0, 2)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_print_without_negative_zero_or_nan() {
        assert_eq!(num(-0.0, 2), "0.00");
        assert_eq!(num(-0.0001, 2), "0.00");
        assert_eq!(num(-0.5, 1), "-0.5");
        assert_eq!(num(f64::NAN, 2), "—");
        assert_eq!(num(f64::INFINITY, 2), "—");
        assert_eq!(table_cell(44, 0.016449), "44/1.6");
    }
}
