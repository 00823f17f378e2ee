//! The formation control loop: one cycle reads every robot and this period's setpoint frame,
//! runs the tasks, commands every robot and measures itself; then it sleeps to the next
//! absolute deadline.

use hal::{Clock, Nanos, Reading};

use crate::alloc_count::thread_allocations;
use crate::events::EventBuffer;
use crate::runtime::stopwatch::MonotonicStopwatch;
use crate::runtime::{LoopStats, Stopwatch};

use super::tasks::{FormationInputs, FormationOutputs, FormationTaskConfig, FormationTasks};
use super::{MAX_ROBOTS, PointFleet, PointState, SetpointFeed, SetpointFrame};

/// Where the loop's setpoint frames come from: the trajectory thread's queue, or a script in
/// tests.
pub trait FrameSource {
    /// The next frame, if one is ready (lock-free, allocation-free).
    fn next_frame(&mut self) -> Option<SetpointFrame>;
}

impl FrameSource for SetpointFeed {
    fn next_frame(&mut self) -> Option<SetpointFrame> {
        self.pop()
    }
}

/// The loop over a clock `C`, a fleet `F` and a frame source `S`.
pub struct FormationLoop<C: Clock, F: PointFleet, S: FrameSource> {
    clock: C,
    fleet: F,
    source: S,
    tasks: FormationTasks,
    stats: LoopStats,
    events: EventBuffer,
    watch: MonotonicStopwatch,
    inputs: FormationInputs,
    outputs: FormationOutputs,
    period_ns: Nanos,
    deadline: Nanos,
    started: bool,
    motion_start_ns: Option<Nanos>,
    next_index: u64,
    feed_ended: bool,
    command_faults: u64,
}

impl<C: Clock, F: PointFleet, S: FrameSource> FormationLoop<C, F, S> {
    /// Builds the loop (start-up).
    pub fn new(clock: C, fleet: F, source: S, config: &FormationTaskConfig) -> Self {
        Self {
            clock,
            fleet,
            source,
            tasks: FormationTasks::new(config),
            stats: LoopStats::default(),
            events: EventBuffer::default(),
            watch: MonotonicStopwatch,
            inputs: FormationInputs::default(),
            outputs: FormationOutputs::default(),
            period_ns: config.period_ns.max(1),
            deadline: 0,
            started: false,
            motion_start_ns: None,
            next_index: 0,
            feed_ended: false,
            command_faults: 0,
        }
    }

    /// Runs one cycle (no sleeping). Allocation-free, non-blocking, panic-free.
    pub fn cycle(&mut self) {
        let wake = self.clock.now();
        if !self.started {
            self.deadline = wake;
            self.started = true;
        }
        let jitter = wake.saturating_sub(self.deadline);
        let allocs0 = thread_allocations();
        let t0 = self.watch.now_ns();
        let m = self.tasks.config().robots;

        // Read: every robot, then this period's frame.
        self.inputs.now_ns = wake;
        for i in 0..m.min(MAX_ROBOTS) {
            self.inputs.readings[i] = self.fleet.read(i, wake);
        }
        self.read_frame(wake);

        // Tasks.
        self.tasks.process(
            &self.inputs,
            &mut self.outputs,
            &mut self.events,
            &mut self.stats,
            &self.watch,
        );

        // Write.
        for i in 0..m.min(MAX_ROBOTS) {
            if self.fleet.command(i, self.outputs.accel[i], wake).is_err() {
                self.command_faults += 1;
            }
        }

        let compute = self.watch.now_ns().saturating_sub(t0);
        let allocs = thread_allocations().saturating_sub(allocs0);
        let missed = jitter.saturating_add(compute) > self.period_ns;
        self.stats.end_cycle(jitter, compute, missed, allocs);
        self.deadline += self.period_ns;
        if self.deadline <= wake {
            let behind = (wake - self.deadline) / self.period_ns + 1;
            self.deadline += behind * self.period_ns;
        }
    }

    /// Takes the frame due now: frame k applies k periods after the first frame arrived. Frames
    /// a late cycle skipped are dropped (at most the queue's length, so bounded).
    fn read_frame(&mut self, now: Nanos) {
        self.inputs.frame = None;
        self.inputs.frame_due = self.motion_start_ns.is_some() && !self.feed_ended;
        if self.feed_ended {
            return;
        }
        let due = self
            .motion_start_ns
            .map_or(0, |t0| now.saturating_sub(t0) / self.period_ns);
        for _ in 0..super::trajectory::FEED_CAPACITY {
            if self.motion_start_ns.is_some() && self.next_index > due {
                break;
            }
            let Some(f) = self.source.next_frame() else {
                break;
            };
            if self.motion_start_ns.is_none() {
                self.motion_start_ns = Some(now);
            }
            self.next_index = f.index + 1;
            if f.last {
                self.feed_ended = true;
            }
            if f.index >= due || f.last {
                self.inputs.frame = Some(f);
                break;
            }
        }
    }

    /// Sleeps until the next cycle's deadline (in lock-step: advances the world to it).
    pub fn sleep(&mut self) {
        self.clock.sleep_until(self.deadline);
    }

    /// When the first setpoint frame was tracked, controller time, ns.
    pub fn motion_start_ns(&self) -> Option<Nanos> {
        self.motion_start_ns
    }

    /// The last cycle's inputs.
    pub fn inputs(&self) -> &FormationInputs {
        &self.inputs
    }

    /// The last cycle's outputs.
    pub fn outputs(&self) -> &FormationOutputs {
        &self.outputs
    }

    /// Events since the last [`Self::clear_events`].
    pub fn events(&self) -> &EventBuffer {
        &self.events
    }

    /// Forgets logged events.
    pub fn clear_events(&mut self) {
        self.events.clear();
    }

    /// Statistics so far.
    pub fn stats(&self) -> &LoopStats {
        &self.stats
    }

    /// The tasks.
    pub fn tasks(&self) -> &FormationTasks {
        &self.tasks
    }

    /// The frame source.
    pub fn source(&self) -> &S {
        &self.source
    }

    /// The clock.
    pub fn clock(&self) -> &C {
        &self.clock
    }

    /// Commands the robots refused.
    pub fn command_faults(&self) -> u64 {
        self.command_faults
    }

    /// Commands every robot to brake (shut-down path, outside the cycle).
    pub fn stop_robots(&mut self) {
        let now = self.clock.now();
        let m = self.tasks.config().robots;
        for i in 0..m {
            let r: Reading<PointState> = self.fleet.read(i, now);
            let v = r.value.v;
            let _ = self.fleet.command(i, [-v[0], -v[1]], now);
        }
    }
}
