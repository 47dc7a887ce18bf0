//! The loop's clock, and the executor's observer that paces, logs and stops one goal.

use std::time::{Duration, Instant};

use grasp_frame::GraspFrame;
use pom_control::{Command, Flow, Observe, PaceAt, Parts};

use crate::RunTracker;
use crate::log::{Iteration, LogError, LogWriter, Record};
use crate::signal::StopFlag;

/// The loop's clock and counters, kept across goals (and used by homing and forming).
#[derive(Debug)]
pub(crate) struct Pacer {
    pub(crate) start: Instant,
    period: Duration,
    pub(crate) stop: StopFlag,
    /// When the present iteration began (its frame was taken).
    frame_at: Option<Instant>,
    /// Simulated time since `frame_at` (the twin's plant and rendering).
    sim: Duration,
    /// The last iteration's own time, and whether it overran the period.
    work: Duration,
    late: bool,
    pub(crate) late_count: usize,
    pub(crate) iterations: usize,
    /// The tracking time (less simulation) of the last observation: it is spent after that
    /// observation's frame, so it is part of the *next* iteration's work.
    last_track: Duration,
}

impl Pacer {
    pub(crate) fn new(start: Instant, period: Duration, stop: StopFlag) -> Self {
        Self {
            start,
            period,
            stop,
            frame_at: None,
            sim: Duration::ZERO,
            work: Duration::ZERO,
            late: false,
            late_count: 0,
            iterations: 0,
            last_track: Duration::ZERO,
        }
    }

    /// Adds simulated time spent since the frame (not counted against the deadline).
    pub(crate) fn add_sim(&mut self, sim: Duration) {
        self.sim += sim;
    }

    /// Sleeps until the next frame is due — waking at least every 10 ms to look at the stop
    /// flag — and marks the iteration late when its own work overran the period; then the next
    /// frame begins.
    pub(crate) fn pace(&mut self) {
        if let Some(at) = self.frame_at {
            self.work = at.elapsed().saturating_sub(self.sim);
            self.late = self.work > self.period;
            if !self.late {
                let mut left = self.period - self.work;
                while !left.is_zero() && !self.stop.requested() {
                    let nap = left.min(Duration::from_millis(10));
                    std::thread::sleep(nap);
                    left = left.saturating_sub(nap);
                }
            }
        }
        self.frame_at = Some(Instant::now());
        self.sim = Duration::ZERO;
    }

    fn t(&self) -> f64 {
        self.frame_at
            .unwrap_or(self.start)
            .duration_since(self.start)
            .as_secs_f64()
    }
}

/// One goal's observer: paces each observation, writes one [`Iteration`] per observed POM, and
/// stops the goal (`Termination::Interrupted`) on a stop request or a log that cannot be
/// written.
pub(crate) struct GoalObserver<'a> {
    pub(crate) log: &'a mut LogWriter,
    pub(crate) pacer: &'a mut Pacer,
    pub(crate) goal: usize,
    pub(crate) goal_position: [f64; 3],
    /// The log's error, if writing failed (the goal was stopped for it).
    pub(crate) error: Option<LogError>,
}

impl GoalObserver<'_> {
    fn stop_flow(&self) -> Flow {
        if self.pacer.stop.requested() {
            Flow::Stop
        } else {
            Flow::Continue
        }
    }
}

impl<H, T: RunTracker, M> Observe<H, T, M> for GoalObserver<'_> {
    /// Keeps the loop rate: simulated time of failed attempts set aside, sleeps until the frame
    /// is due (waking for a stop), then stops the goal when a stop was asked.
    fn pace(&mut self, _at: PaceAt, parts: Parts<'_, H, T, M>) -> Flow {
        let sim = parts.tracker.take_sim_time();
        self.pacer.add_sim(sim);
        self.pacer.pace();
        self.stop_flow()
    }

    /// A stop asked since the frame: nothing more is sent.
    fn command(&mut self, _command: &Command<'_>, _parts: Parts<'_, H, T, M>) -> Flow {
        self.stop_flow()
    }

    fn iteration(&mut self, it: &pom_control::Iteration<'_>, parts: Parts<'_, H, T, M>) -> Flow {
        let sim = parts.tracker.take_sim_time();
        let quality = parts.tracker.quality();
        let p = &mut *self.pacer;
        p.add_sim(sim);
        let first = it.index == 0;
        // Iteration i's work runs from frame i − 1 to frame i: the tracking of observation
        // i − 1 (done after its frame), then the planner and the bus of step i. This
        // observation's own tracking counts in the next record.
        let track = std::mem::replace(&mut p.last_track, it.timings.tracker.saturating_sub(sim));
        let c = it.command.as_ref();
        let record = Iteration {
            t: p.t(),
            goal: self.goal,
            i: it.index,
            a: c.map(|c| c.positions.to_vec()),
            a_dot_requested: c.map(|c| c.requested.to_vec()),
            a_dot_sent: c.map(|c| c.sent.to_vec()),
            x: origin_and_rotation_vector(it.grasp),
            triangle: it.triangle.sides(),
            pom: [it.pom.x, it.pom.y, it.pom.z],
            goal_position: self.goal_position,
            distance: it.distance,
            quality,
            late: p.late && !first,
            work_s: if first { 0.0 } else { p.work.as_secs_f64() },
            sim_s: sim.as_secs_f64(),
            bus_s: if first {
                0.0
            } else {
                it.timings.hand.as_secs_f64()
            },
            track_s: if first { 0.0 } else { track.as_secs_f64() },
            map_s: if first {
                0.0
            } else {
                it.timings.plan.as_secs_f64()
            },
            mode: Some(it.mode),
        };
        p.late_count += usize::from(record.late);
        p.iterations += usize::from(!first);
        if let Err(e) = self.log.write(&Record::Iteration(record)) {
            // A run that cannot be logged stops: nothing more is sent.
            self.error = Some(e);
            return Flow::Stop;
        }
        self.stop_flow()
    }
}

/// The grasp frame X as the log has it: origin, m, and rotation vector, rad.
pub(crate) fn origin_and_rotation_vector(g: &GraspFrame) -> [f64; 6] {
    let pose = g.pose();
    let t = pose.translation.vector;
    let r = pose.rotation.scaled_axis();
    [t.x, t.y, t.z, r.x, r.y, r.z]
}
