//! `dexmanip run`'s lengths: every length flag names its unit (`--object-mm`, …); the older
//! names in metres still work, hidden, with a deprecation note. The runner takes metres.

use super::Common;

/// A length given in mm under its new flag, or in metres under its old one (with a note), in
/// metres.
pub(super) fn metres<const N: usize>(
    mm: Option<[f64; N]>,
    m: Option<[f64; N]>,
    old: &str,
    new: &str,
) -> Option<[f64; N]> {
    match (mm, m) {
        (Some(mm), _) => Some(mm.map(|v| v / 1e3)),
        (None, Some(m)) => {
            crate::cli::out::deprecated(old, new, "the same length in mm, 1000 times the value");
            Some(m)
        }
        (None, None) => None,
    }
}

impl Common {
    /// The lengths in metres, from the unit-named flags or their deprecated metre names.
    pub(super) fn in_metres(&self) -> Self {
        let mut c = self.clone();
        c.object = metres(self.object_mm, self.object_m, "--object", "--object-mm");
        c.twin_object = metres(
            self.twin_object_mm,
            self.twin_object_m,
            "--twin-object",
            "--twin-object-mm",
        );
        c.pom_height = metres(
            self.pom_height_mm.map(|v| [v]),
            self.pom_height_m.map(|v| [v]),
            "--pom-height",
            "--pom-height-mm",
        )
        .map(|[v]| v);
        c.triangle_tolerance = metres(
            Some([self.triangle_tolerance_mm]).filter(|_| self.triangle_tolerance_m.is_none()),
            self.triangle_tolerance_m.map(|v| [v]),
            "--triangle-tolerance",
            "--triangle-tolerance-mm",
        )
        .map_or(5e-3, |[v]| v);
        c
    }
}
