//! Bounds on counts a user can ask for: refused before anything is allocated when the machine
//! could not hold them, with the flag, the limit and why (instead of an allocation abort).

use super::CliError;

/// The memory available to this process, bytes: `MemAvailable` of `/proc/meminfo`, or `None`
/// where that cannot be read.
fn available_memory() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    kib.checked_mul(1024)
}

fn human(bytes: f64) -> String {
    let units = ["B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"];
    let mut v = bytes;
    let mut i = 0;
    while v >= 1024.0 && i + 1 < units.len() {
        v /= 1024.0;
        i += 1;
    }
    format!("{v:.1} {}", units[i])
}

/// Refuses `flag n` when `n` items of about `bytes_each` bytes (`what`: "a pair") cannot fit in
/// the memory available (or in the address space, where that is unknown).
///
/// # Errors
/// [`CliError::BadInput`] naming the flag, the estimate, the memory available and the largest
/// count that fits.
pub(crate) fn check_memory(
    flag: &str,
    n: usize,
    bytes_each: u64,
    what: &str,
) -> Result<(), CliError> {
    let need = (n as f64) * (bytes_each as f64);
    let (limit, source) = match available_memory() {
        Some(a) => (a as f64, "available"),
        None => (isize::MAX as f64, "addressable"),
    };
    if need <= limit {
        return Ok(());
    }
    let most = (limit / bytes_each as f64).floor() as u64;
    Err(CliError::BadInput(format!(
        "{flag} {n} is more than this machine can hold: about {bytes_each} bytes {what}, {} in all, and {} is {source} (at most about {most})",
        human(need),
        human(limit)
    )))
}

/// The most bytes an input read whole may have: a quarter of the memory available (1 GiB where
/// that is unknown).
pub(crate) fn read_limit() -> u64 {
    available_memory().map_or(1 << 30, |a| a / 4)
}

/// Reads a small text input (a hand model file) whole, refusing more than `max` bytes — a model
/// file is a few kilobytes of JSON; `/dev/zero` must not be read for ever.
///
/// # Errors
/// The I/O error's message, or why the file is refused.
pub(crate) fn read_small_text(path: &std::path::Path, max: u64) -> Result<String, String> {
    use std::io::Read;
    let file = std::fs::File::open(path).map_err(|e| e.to_string())?;
    let mut bytes = Vec::new();
    file.take(max + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| e.to_string())?;
    if bytes.len() as u64 > max {
        return Err(format!("larger than {max} bytes: not a hand model file"));
    }
    String::from_utf8(bytes).map_err(|e| {
        format!(
            "not a text file: invalid UTF-8 at offset {}",
            e.utf8_error().valid_up_to()
        )
    })
}

/// Memory of one collected pair, bytes: its features and actuation step (f64 each) held about
/// three times over while collecting (per-triangle runs, the merged dataset, the file's bytes),
/// its triangle index and its grasp-frame origin for the coverage figures.
pub(crate) const BYTES_PER_PAIR: u64 = 3 * 8 * (grasp_frame::FEATURE_COUNT as u64 + 3) + 4 + 24;

/// Memory of one Table I waypoint, bytes: the waypoint pose and its outcome for each of the
/// five objects, with room for the controller's per-run state.
pub(crate) const BYTES_PER_WAYPOINT: u64 = 5 * 256;

/// `--waypoints N`: at least one, and no more than the machine can hold.
///
/// # Errors
/// [`CliError::BadInput`] naming the flag.
pub(crate) fn check_waypoints(n: usize) -> Result<(), CliError> {
    if n == 0 {
        return Err(CliError::BadInput("--waypoints must be at least 1".into()));
    }
    check_memory("--waypoints", n, BYTES_PER_WAYPOINT, "a waypoint")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn absurd_counts_are_refused_with_the_flag_and_the_limit() {
        let e = check_memory("--pairs", 1_000_000_000_000, BYTES_PER_PAIR, "a pair").unwrap_err();
        let text = e.to_string();
        assert!(
            text.starts_with(&format!(
                "--pairs 1000000000000 is more than this machine can hold: about {BYTES_PER_PAIR} bytes a pair"
            )),
            "{text}"
        );
        assert!(text.contains("(at most about "), "{text}");
        check_memory("--pairs", 29_000, BYTES_PER_PAIR, "a pair").unwrap();
        assert_eq!(human(1536.0), "1.5 KiB");
    }
}
