//! Where observed pairs came from: the run logs of a hand ([`Observed`]), written beside the
//! pairs' [`Provenance`](crate::Provenance) in a dataset file of format 6, so that pairs observed
//! on a hand are never taken for pairs simulated on a model (`DESIGN.md`, "The world is not the
//! model").

use serde::{Deserialize, Serialize};

use crate::rule::ValidityRule;

/// The logs observed pairs were read from, and any warning their reading recorded.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Observed {
    /// Each log, in the order its pairs were appended.
    pub logs: Vec<ObservedLog>,
    /// Set when logs of different hands or rules were mixed on purpose: what differed. A reader
    /// (`dexmanip train --real`) repeats it.
    pub warning: Option<String>,
}

/// One run log of observed pairs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObservedLog {
    /// The log's path, as given.
    pub path: String,
    /// The hand the run drove, as its log names it (`twin of Model O (nominal)`, `physical …`).
    pub hand: String,
    /// The validity rule of the hand's physics: the twin plant's rule; for a physical hand the
    /// rule of the map that drove it (`None`: the log records none).
    pub rule: Option<ValidityRule>,
    /// The map that drove the run: its file and the hand it was trained on.
    pub map: String,
    /// Pairs kept from it.
    pub kept: u64,
    /// Steps of it not made pairs.
    pub skipped: u64,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{EnergyError, Pairs, Provenance};

    fn observed() -> Observed {
        Observed {
            logs: vec![ObservedLog {
                path: "run.jsonl".into(),
                hand: "twin of Model O".into(),
                rule: Some(ValidityRule::paper()),
                map: "map.bin (Model O)".into(),
                kept: 1,
                skipped: 2,
            }],
            warning: Some("mixed".into()),
        }
    }

    fn pairs() -> Pairs {
        let mut p = Pairs::new();
        p.push(&[0.5; 18], &[0.01, -0.02, 0.0], 0).unwrap();
        p.with_provenance(Some(Provenance {
            hand: "observed: twin of Model O".into(),
            rule: ValidityRule::paper(),
        }))
    }

    #[test]
    fn observed_pairs_are_format_6_and_read_back_whole() {
        let p = pairs().with_observed(Some(observed()));
        let bytes = p.to_bytes();
        assert_eq!(bytes[8], 6);
        assert_eq!(Pairs::from_bytes(&bytes).unwrap(), p);
        // Without the observed part the same pairs are format 3, as before format 6 existed.
        let plain = pairs();
        assert_eq!(plain.to_bytes()[8], 3);
        assert_eq!(
            Pairs::from_bytes(&plain.to_bytes()).unwrap().observed(),
            None
        );
    }

    #[test]
    fn a_header_that_disagrees_with_the_observed_part_is_a_typed_error() {
        let p = pairs().with_observed(Some(observed()));
        let bytes = p.to_bytes();
        // The container's prefix is 24 bytes (magic, version, header and payload lengths); the
        // observed-log count is the header's fifth u64.
        let at = 24 + 32;
        assert_eq!(bytes[at..at + 8], 1u64.to_le_bytes());
        let tail = bytes.len() - 4;
        let mut bad = bytes.clone();
        bad[at] = 2;
        let crc = crc32fast::hash(&bad[..tail]);
        bad[tail..].copy_from_slice(&crc.to_le_bytes());
        assert!(matches!(
            Pairs::from_bytes(&bad),
            Err(EnergyError::CorruptDataset { .. })
        ));
    }
}
