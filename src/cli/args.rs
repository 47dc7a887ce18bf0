//! Value parsers shared by the subcommands' flags.

use underactuated_energy::ValidityRule;

/// Parses `--rule`.
pub(crate) fn parse_rule(s: &str) -> Result<ValidityRule, String> {
    s.parse()
        .map_err(|e: underactuated_energy::EnergyError| e.to_string())
}
