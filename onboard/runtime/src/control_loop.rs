//! The one control loop, for every robot kind: read every endpoint, run the tasks in dependency
//! order, write every endpoint, record, measure; then sleep to the next absolute deadline.
//!
//! Lock-step simulation, paced real time, hardware in the loop and the real robot differ only in
//! the clock and the endpoints handed to it. Nothing in a cycle allocates, blocks or panics:
//! slots were allocated when the graph was built, the record frame buffer when recording started,
//! statistics are fixed-size histograms, events go to a fixed-capacity buffer.

use std::cell::Ref;

use hal::{Clock, Nanos};
use ipc::{SafeReason, Telemetry};

use crate::alloc_count::thread_allocations;
use crate::endpoint::{Endpoint, EndpointError};
use crate::events::{EventBuffer, EventKind, log_event};
use crate::graph::{Graph, GraphMeta, Scheduled};
use crate::health::LoopHealth;
use crate::ports::Io;
use crate::record::format::{FrameEncoder, SectionHeader};
use crate::record::writer::{RecordSink, RecordWriteError};
use crate::slots::{Signal, SlotRef, Slots};
use crate::stats::{LoopStats, MonotonicStopwatch, StatsSummary, Stopwatch};
use crate::task::{Context, TaskSet};

/// Telemetry goes out about once a second (people read it; nothing closes a loop on it).
const TELEMETRY_PERIOD_NS: Nanos = 1_000_000_000;

/// A task in the schedule with its activation state.
pub(crate) struct Running<T> {
    pub s: Scheduled<T>,
    pub activated: bool,
}

/// When a cycle runs.
#[derive(Clone, Copy)]
pub(crate) struct CycleTime {
    pub now_ns: Nanos,
    pub cycle: u64,
    pub period_ns: Nanos,
}

/// Runs every due task once in order (shared by the loop and replay); returns the faulted bits.
pub(crate) fn run_tasks<T: TaskSet>(
    tasks: &mut [Running<T>],
    io: &Io<'_>,
    at: CycleTime,
    events: &mut EventBuffer,
    stats: &mut LoopStats,
    watch: &impl Stopwatch,
) -> u64 {
    let CycleTime {
        now_ns,
        cycle,
        period_ns,
    } = at;
    let mut faulted = 0u64;
    for (i, t) in tasks.iter_mut().enumerate() {
        let due = t.s.divisor <= 1 || cycle.is_multiple_of(u64::from(t.s.divisor));
        if !due {
            continue;
        }
        let mut cx = Context {
            now_ns,
            cycle,
            period_ns,
            source: i as u16,
            events,
        };
        let t0 = watch.now_ns();
        if !t.activated {
            t.s.task.activate(&mut cx, io);
            t.activated = true;
        }
        if let Err(fault) = t.s.task.process(&mut cx, io) {
            t.s.task.safe_output(&mut cx, io);
            cx.event(EventKind::TaskFault { fault });
            if i < 64 {
                faulted |= 1 << i;
            }
        }
        let dt = watch.now_ns().saturating_sub(t0);
        if let Some(ts) = stats.tasks.get_mut(i) {
            ts.compute.record(dt);
            if t.s.budget_ns > 0 && dt > t.s.budget_ns {
                ts.budget_overruns += 1;
                cx.event(EventKind::BudgetOverrun { compute_ns: dt });
            }
        }
    }
    faulted
}

/// Calls `f` on every endpoint with its context (events name it after the tasks).
fn each_endpoint(
    endpoints: &mut [Box<dyn Endpoint>],
    n_tasks: usize,
    at: CycleTime,
    events: &mut EventBuffer,
    mut f: impl FnMut(&mut dyn Endpoint, &mut Context<'_>),
) {
    for (i, e) in endpoints.iter_mut().enumerate() {
        let mut cx = Context {
            now_ns: at.now_ns,
            cycle: at.cycle,
            period_ns: at.period_ns,
            source: (n_tasks + i) as u16,
            events,
        };
        f(e.as_mut(), &mut cx);
    }
}

struct Recorder {
    sink: RecordSink,
    frame: FrameEncoder,
    /// Frames that did not fit in a frame (a value over the frame size): counted, never cut.
    oversized: u64,
}

/// The loop over clock `C` and task set `T`.
pub struct ControlLoop<C: Clock, T: TaskSet> {
    clock: C,
    slots: Slots,
    tasks: Vec<Running<T>>,
    endpoints: Vec<Box<dyn Endpoint>>,
    meta: GraphMeta,
    stats: LoopStats,
    events: EventBuffer,
    watch: MonotonicStopwatch,
    realtime: bool,
    period_ns: Nanos,
    deadline: Nanos,
    cycle: u64,
    started: bool,
    faulted: u64,
    last_telemetry: Option<Nanos>,
    recorder: Option<Recorder>,
    /// Clock time that logged event times count from (the mission's start).
    time_origin_ns: Nanos,
}

impl<C: Clock, T: TaskSet> ControlLoop<C, T> {
    /// Builds the loop and configures every endpoint (start-up: allocates). `realtime` says
    /// whether the clock is real: only then do deadline misses count toward the overrun streak
    /// the tasks see (in lock-step a slow cycle costs the simulated robot nothing).
    pub fn new(clock: C, graph: Graph<T>, realtime: bool) -> Result<Self, EndpointError> {
        let Graph {
            slots,
            tasks,
            mut endpoints,
            meta,
        } = graph;
        for e in &mut endpoints {
            e.configure()?;
        }
        let period_ns = meta.description.period_ns.max(1);
        let n = tasks.len();
        Ok(Self {
            clock,
            slots,
            tasks: tasks
                .into_iter()
                .map(|s| Running {
                    s,
                    activated: false,
                })
                .collect(),
            endpoints,
            meta,
            stats: LoopStats::new(n),
            events: EventBuffer::default(),
            time_origin_ns: 0,
            watch: MonotonicStopwatch,
            realtime,
            period_ns,
            deadline: 0,
            cycle: 0,
            started: false,
            faulted: 0,
            last_telemetry: None,
            recorder: None,
        })
    }

    /// Activates every endpoint (just before the first cycle).
    pub fn activate(&mut self) -> Result<(), EndpointError> {
        // The loop runs on this thread from now on: its log records must not allocate.
        crate::rt_log::mark_realtime_thread();
        let now = self.clock.now();
        for e in &mut self.endpoints {
            e.activate(now)?;
        }
        Ok(())
    }

    /// Records every cycle from now on into `sink`, as a section described by `section` (whose
    /// graph field is filled in here); outside the cycle.
    pub fn record_into(
        &mut self,
        mut sink: RecordSink,
        mut section: SectionHeader,
    ) -> Result<(), RecordWriteError> {
        section.graph = self.meta.description.clone();
        sink.begin_section(&section)?;
        self.recorder = Some(Recorder {
            sink,
            frame: FrameEncoder::default(),
            oversized: 0,
        });
        Ok(())
    }

    /// Stops recording and gives the sink back (to record the next run into the same file).
    pub fn take_record(&mut self) -> Option<RecordSink> {
        self.recorder.take().map(|r| {
            if r.oversized > 0 {
                log::error!(
                    "record: {} frames were larger than a frame can be and were left out",
                    r.oversized
                );
            }
            r.sink
        })
    }

    /// Waits (outside the cycle) until the record has room for a frame: lock-step runs lose none.
    pub fn wait_for_record_room(&self) {
        if let Some(r) = &self.recorder {
            r.sink.wait_for_room(RecordSink::FRAME_ROOM);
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
        let cycle = self.cycle;
        let due = self
            .last_telemetry
            .is_none_or(|t| wake.saturating_sub(t) >= TELEMETRY_PERIOD_NS);
        let telemetry = due.then(|| self.telemetry(wake));
        if due {
            self.last_telemetry = Some(wake);
        }
        self.slots.begin_cycle(cycle);
        let io = Io::new(&self.slots);
        let n_tasks = self.tasks.len();

        // The loop's own slots, then every endpoint's readings.
        if let Some(lp) = &self.meta.loop_ports {
            let health = LoopHealth {
                overrun_streak: if self.realtime {
                    self.stats.overrun_streak
                } else {
                    0
                },
                faulted_tasks: self.faulted,
            };
            let _ = io.write(lp.health, health);
            let _ = io.write(lp.telemetry, telemetry);
        }
        let at = CycleTime {
            now_ns: wake,
            cycle,
            period_ns: self.period_ns,
        };
        each_endpoint(
            &mut self.endpoints,
            n_tasks,
            at,
            &mut self.events,
            |e, cx| e.read(cx, &io),
        );
        if let Some(r) = &mut self.recorder {
            r.frame.begin(cycle, wake);
            for &s in &self.meta.sources {
                encode_value(&mut r.frame, &self.slots, s);
            }
        }

        self.faulted = run_tasks(
            &mut self.tasks,
            &io,
            at,
            &mut self.events,
            &mut self.stats,
            &self.watch,
        );

        each_endpoint(
            &mut self.endpoints,
            n_tasks,
            at,
            &mut self.events,
            |e, cx| e.write(cx, &io),
        );
        if let Some(r) = &mut self.recorder {
            for &s in &self.meta.sinks {
                encode_value(&mut r.frame, &self.slots, s);
            }
            match r.frame.finish() {
                Some(block) => {
                    r.sink.push_frame(block);
                }
                None => r.oversized += 1,
            }
        }

        let compute = self.watch.now_ns().saturating_sub(t0);
        let allocs = thread_allocations().saturating_sub(allocs0);
        let missed = jitter.saturating_add(compute) > self.period_ns;
        self.stats.end_cycle(jitter, compute, missed, allocs);
        self.cycle += 1;
        self.deadline += self.period_ns;
        if self.deadline <= wake {
            // Far behind (a stall): skip the lost periods rather than run a burst of cycles.
            let behind = (wake - self.deadline) / self.period_ns + 1;
            self.deadline += behind * self.period_ns;
        }
    }

    fn telemetry(&self, now: Nanos) -> Telemetry {
        Telemetry {
            stamp_ns: now,
            cycles: self.stats.cycles,
            deadline_misses: self.stats.deadline_misses,
            jitter_p99_ns: self.stats.jitter.quantile(0.99),
            compute_max_ns: self.stats.compute.max(),
            alloc_per_cycle_max: self.stats.alloc_per_cycle_max,
            safe_state: if self.faulted != 0 {
                SafeReason::TaskFault.bit()
            } else {
                0
            },
            reserved: 0,
        }
    }

    /// Lets every endpoint do its between-cycles work (outside the measured cycle; it may
    /// allocate): call it once before the first cycle and between cycles. [`Self::sleep`] does
    /// it again on waking.
    pub fn between_cycles(&mut self) {
        for e in &mut self.endpoints {
            e.between_cycles();
        }
    }

    /// Sleeps until the next cycle's deadline (in lock-step: advances the world to it), then
    /// does the between-cycles work again: an iceoryx2 publisher that appeared while the loop
    /// slept (a bridge or planner restarting) is connected here, since connecting allocates,
    /// and not by the next cycle's receive. What remains is the microseconds from here to the
    /// cycle's start.
    pub fn sleep(&mut self) {
        self.clock.sleep_until(self.deadline);
        self.between_cycles();
    }

    /// Before the first cycle: the first deadline is `first` on the loop's clock (the next
    /// [`sleep`](Self::sleep) waits for it), so that loops sharing a clock cycle on one grid (a
    /// distributed team whose plan starts on a period boundary). Without it the first cycle's
    /// wake-up is its deadline. After the first cycle it does nothing and says so.
    pub fn start_at(&mut self, first: Nanos) -> bool {
        if self.started {
            return false;
        }
        self.deadline = first;
        self.started = true;
        true
    }

    /// The next cycle's deadline.
    pub fn deadline(&self) -> Nanos {
        self.deadline
    }

    /// Cycles run.
    pub fn cycles(&self) -> u64 {
        self.cycle
    }

    /// Statistics so far.
    pub fn stats(&self) -> &LoopStats {
        &self.stats
    }

    /// The statistics as printed in JSON (allocates: outside the cycle).
    pub fn summary(&self) -> StatsSummary {
        let names: Vec<&str> = self.tasks.iter().map(|t| t.s.name.as_str()).collect();
        let budgets: Vec<u64> = self.tasks.iter().map(|t| t.s.budget_ns).collect();
        self.stats.summary(&names, &budgets)
    }

    /// Events since the last [`Self::log_events`].
    pub fn events(&self) -> &EventBuffer {
        &self.events
    }

    /// Logs the events since the last call by name, and forgets them (outside the cycle).
    pub fn log_events(&mut self) {
        for e in self.events.as_slice() {
            log_event(e, &self.meta.names, self.time_origin_ns);
        }
        self.events.clear();
    }

    /// Logged event times count from `origin_ns` of the loop's clock (the mission's start, so a
    /// real-time run logs mission time rather than the machine's uptime).
    pub fn set_time_origin(&mut self, origin_ns: Nanos) {
        self.time_origin_ns = origin_ns;
    }

    /// Task names in run order, then endpoints, then `loop`.
    pub fn source_names(&self) -> &[String] {
        &self.meta.names
    }

    /// The slots (for a mission's metrics between cycles).
    pub fn slots(&self) -> &Slots {
        &self.slots
    }

    /// A typed handle on slot `name`.
    pub fn slot<S: Signal>(&self, name: &str) -> Result<SlotRef<S>, String> {
        self.slots.handle(name)
    }

    /// Reads a slot between cycles.
    pub fn read<S: Signal>(&self, r: SlotRef<S>) -> Option<Ref<'_, S>> {
        self.slots.read(r)
    }

    /// The endpoint named `name` as its concrete type `E` (outside the cycle).
    pub fn endpoint<E: 'static>(&mut self, name: &str) -> Option<&mut E> {
        self.endpoints
            .iter_mut()
            .find(|e| e.name() == name)
            .and_then(|e| e.as_any_mut().downcast_mut::<E>())
    }

    /// The clock.
    pub fn clock(&self) -> &C {
        &self.clock
    }

    /// Puts every endpoint in its safe state (shut-down, a lost world), outside the cycle.
    pub fn safe_state(&mut self) {
        let now = self.clock.now();
        for e in &mut self.endpoints {
            e.safe_state(now);
        }
    }

    /// Ends the loop: every endpoint to its safe state, then deactivated; the record's sink,
    /// when recording, is given back.
    pub fn shut_down(mut self) -> Option<RecordSink> {
        self.safe_state();
        let now = self.clock.now();
        for e in &mut self.endpoints {
            e.deactivate(now);
        }
        self.take_record()
    }
}

/// Appends slot `s` to a frame: its written flag and its bytes.
pub(crate) fn encode_value(frame: &mut FrameEncoder, slots: &Slots, s: usize) {
    frame.value(slots.written_this_cycle(s), |buf| slots.encode(s, buf).ok());
}
