//! The control path allocates nothing: a whole goal through the executor, with an observer that
//! paces and reads every iteration, counted by a global allocator on this thread alone.

use crate::common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use common::*;
use nalgebra::Vector3;
use pom_control::{
    ControllerParams, Flow, Iteration, Observe, PaceAt, Parts, PathRecorder, Termination,
};

struct Counting;

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

// SAFETY: forwards to the system allocator; the counters are const thread-locals, which
// allocate nothing.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.with(Cell::get) {
            ALLOCATIONS.with(|a| a.set(a.get() + 1));
        }
        // SAFETY: the caller's layout, passed on.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` came from `System.alloc` with this layout.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

fn allocations_in(f: impl FnOnce()) -> usize {
    ALLOCATIONS.with(|a| a.set(0));
    COUNTING.with(|c| c.set(true));
    f();
    COUNTING.with(|c| c.set(false));
    ALLOCATIONS.with(Cell::get)
}

/// Reads everything an iteration shows and paces every observation, keeping nothing.
#[derive(Debug, Default)]
struct Reader {
    sum: f64,
    paces: usize,
}

impl Observe<DoubleHand, DoubleTracker, DoubleMap> for Reader {
    fn pace(
        &mut self,
        _at: PaceAt,
        parts: Parts<'_, DoubleHand, DoubleTracker, DoubleMap>,
    ) -> Flow {
        self.paces += 1;
        self.sum += parts.tracker.0.borrow().a[0];
        Flow::Continue
    }
    fn iteration(
        &mut self,
        it: &Iteration<'_>,
        _parts: Parts<'_, DoubleHand, DoubleTracker, DoubleMap>,
    ) -> Flow {
        self.sum += it.distance + it.triangle.sides()[0] + it.timings.tracker.as_secs_f64();
        if let Some(c) = it.command {
            self.sum += c
                .requested
                .iter()
                .chain(c.sent)
                .chain(c.positions)
                .sum::<f64>();
            self.sum += c.reference.translation.norm();
        }
        Flow::Continue
    }
}

#[test]
fn a_goal_through_the_executor_allocates_nothing() {
    let (shared, mut c) = setup(wide(), 1.0, ControllerParams::new().tracker_retries(2));
    let goal = start_pom(&shared) + Vector3::new(0.008, -0.004, 0.002);
    let back = start_pom(&shared);
    let mut reader = Reader::default();
    // Dropped frames within the retries too.
    shared.borrow_mut().drop_frames = 2;
    let mut outcomes = Vec::with_capacity(2);
    let n = allocations_in(|| {
        outcomes.push(c.reach(&goal, &mut reader).expect("finite goal"));
        outcomes.push(c.reach(&back, &mut ()).expect("finite goal"));
    });
    assert!(
        outcomes
            .iter()
            .all(|o| o.termination == Termination::Reached),
        "{outcomes:?}"
    );
    assert!(reader.paces > outcomes[0].iterations && reader.sum.is_finite());
    assert_eq!(n, 0, "the control path allocated");
    // The counter counts: a path recorder allocates.
    let mut path = PathRecorder::default();
    assert!(allocations_in(|| drop(c.reach(&goal, &mut path))) > 0);
}
