//! `Forest::predict_into` allocates nothing: counted with a global allocator on the test's own
//! thread alone (the harness's thread, or the fit's worker threads, may allocate at any moment
//! on a loaded machine — a wait on a channel allocates its first time — and are not the call
//! under test).

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use forest::ForestParams;
use forest::synthetic::regression_15x3;

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    /// Whether this thread's allocations are counted (the test's thread only).
    static COUNTED: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

// SAFETY: every call is forwarded unchanged to the system allocator; only a counter is added.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTED.try_with(std::cell::Cell::get).unwrap_or(false) {
            ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        }
        // SAFETY: the caller's layout contract is passed on as is.
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` was allocated by `System.alloc` with this layout.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn predict_into_does_not_allocate() {
    COUNTED.with(|c| c.set(true));
    let data = regression_15x3(300, 4).unwrap();
    let forest = ForestParams::new().n_trees(40).seed(2).fit(&data).unwrap();
    let rows: Vec<Vec<f64>> = data.x().iter_rows().map(<[f64]>::to_vec).collect();
    let mut out = [0.0; 3];
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    for row in &rows {
        forest.predict_into(row, &mut out).unwrap();
    }
    let after = ALLOCATIONS.load(Ordering::SeqCst);
    assert_eq!(after - before, 0, "predict_into allocated");
    // The counter works: an allocating call is seen.
    let v = forest.predict_row(&rows[0]).unwrap();
    assert!(ALLOCATIONS.load(Ordering::SeqCst) > after && v.len() == 3);
}
