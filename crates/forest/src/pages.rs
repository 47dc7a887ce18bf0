//! Backing the node and value tables with transparent huge pages where the system offers them.
//!
//! One query walks about 200 root-to-leaf paths through tens of megabytes of nodes. With 4 KiB
//! pages nearly every step below a tree's top levels misses the TLB and waits on a page walk, and
//! the few page walkers a core has also cap how many of the lock-step walks are in flight. On
//! Linux a table is therefore allocated first, advised `MADV_HUGEPAGE` before anything is written
//! to it, and then filled, so that the kernel backs it with 2 MiB pages when transparent huge
//! pages are set to `always` or `madvise`. Where they are off, or on other systems, nothing
//! changes but speed: the advice is best-effort and a refusal is ignored.

/// The huge-page size advised for.
#[cfg(target_os = "linux")]
const HUGE: usize = 2 << 20;

/// An empty vector with room for `n` items, advised for huge pages before anything is written.
pub(crate) fn with_capacity<T>(n: usize) -> Vec<T> {
    let v = Vec::with_capacity(n);
    advise(&v);
    v
}

/// A copy of `src` in a new allocation advised for huge pages before it is filled.
pub(crate) fn copy_of<T: Copy>(src: &[T]) -> Vec<T> {
    let mut v = with_capacity(src.len());
    v.extend_from_slice(src);
    v
}

/// Advises the whole 2 MiB-aligned pages inside `v`'s allocation for huge pages.
#[cfg(target_os = "linux")]
fn advise<T>(v: &Vec<T>) {
    let bytes = v.capacity() * size_of::<T>();
    let start = v.as_ptr() as usize;
    let first = start.next_multiple_of(HUGE);
    let end = (start + bytes) / HUGE * HUGE;
    if end > first {
        // SAFETY: [first, end) lies inside the allocation `v` owns. MADV_HUGEPAGE changes only
        // how the kernel backs those pages, never their contents or validity; a failure (EINVAL
        // where huge pages are compiled out) leaves the memory as it was and is ignored.
        unsafe {
            libc::madvise(first as *mut libc::c_void, end - first, libc::MADV_HUGEPAGE);
        }
    }
}

#[cfg(not(target_os = "linux"))]
fn advise<T>(_: &Vec<T>) {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn copy_is_equal() {
        let src: Vec<u64> = (0..1000).collect();
        assert_eq!(copy_of(&src), src);
        assert!(copy_of::<u32>(&[]).is_empty());
    }

    /// Where the kernel offers transparent huge pages on advice, a large copy is backed by them.
    #[cfg(target_os = "linux")]
    #[test]
    fn large_copy_gets_huge_pages_when_offered() {
        let mode = std::fs::read_to_string("/sys/kernel/mm/transparent_hugepage/enabled")
            .unwrap_or_default();
        if !(mode.contains("[madvise]") || mode.contains("[always]")) {
            eprintln!("transparent huge pages are off here ({mode:?}): nothing to check");
            return;
        }
        let src = vec![7u64; (16 << 20) / 8];
        let v = copy_of(&src);
        // The advised middle of the allocation is a mapping of its own (madvise splits it off).
        let addr = v.as_ptr() as usize + (8 << 20);
        let huge_kib = smaps_anon_huge_kib(addr).expect("the copy's mapping is in smaps");
        assert!(
            huge_kib >= 2048,
            "{huge_kib} KiB of huge pages under the copy"
        );
    }

    /// `AnonHugePages` of the mapping containing `addr`, from /proc/self/smaps.
    #[cfg(target_os = "linux")]
    fn smaps_anon_huge_kib(addr: usize) -> Option<usize> {
        let smaps = std::fs::read_to_string("/proc/self/smaps").ok()?;
        let mut inside = false;
        for line in smaps.lines() {
            let head = line.split_whitespace().next().unwrap_or("");
            if let Some((a, b)) = head.split_once('-')
                && let (Ok(a), Ok(b)) = (usize::from_str_radix(a, 16), usize::from_str_radix(b, 16))
            {
                inside = (a..b).contains(&addr);
            } else if inside && let Some(rest) = line.strip_prefix("AnonHugePages:") {
                return rest.trim().trim_end_matches("kB").trim().parse().ok();
            }
        }
        None
    }
}
