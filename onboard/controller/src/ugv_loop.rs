//! The UGV control loop: one cycle reads `hal` and the ports, runs the tasks, writes the base and
//! the ports, and measures itself; then it sleeps to the next absolute deadline.

use hal::base::DriveBase;
use hal::wifi::WifiAdapters;
use hal::{Clock, Error, ErrorKind, Nanos};
use ipc::Telemetry;

use crate::alloc_count::thread_allocations;
use crate::events::EventBuffer;
use crate::ports::{Expectation, MessagePorts};
use crate::record::{Frame, encode_frame};
use crate::runtime::stopwatch::MonotonicStopwatch;
use crate::runtime::{LoopStats, Stopwatch};
use crate::ugv::{UgvInputs, UgvOutputs, UgvTaskConfig, UgvTasks};

/// Telemetry goes out about once a second (ours: operators read it, nothing closes a loop on it).
const TELEMETRY_PERIOD_NS: Nanos = 1_000_000_000;

/// The loop over a clock `C`, a drive base `B` and a set of WiFi adapters `W`
/// (`hal::wifi::NoWifi` for a robot without WiFi).
pub struct UgvLoop<C: Clock, B: DriveBase, W: WifiAdapters> {
    clock: C,
    base: B,
    wifi: W,
    tasks: UgvTasks,
    stats: LoopStats,
    events: EventBuffer,
    watch: MonotonicStopwatch,
    inputs: UgvInputs,
    outputs: UgvOutputs,
    frame: Frame,
    record: bool,
    frame_ok: bool,
    realtime: bool,
    period_ns: Nanos,
    deadline: Nanos,
    started: bool,
    base_fault: Option<ErrorKind>,
    last_telemetry: Option<Nanos>,
}

impl<C: Clock, B: DriveBase, W: WifiAdapters> UgvLoop<C, B, W> {
    /// Builds the loop (start-up: allocates). `realtime` says whether the clock is real: only
    /// then do deadline misses count toward the overrun safe state (in lock-step a slow cycle
    /// costs the simulated robot nothing, and wall time must not leak into the outputs).
    pub fn new(
        clock: C,
        base: B,
        wifi: W,
        config: &UgvTaskConfig,
        record: bool,
        realtime: bool,
    ) -> Self {
        Self {
            clock,
            base,
            wifi,
            tasks: UgvTasks::new(config),
            stats: LoopStats::default(),
            events: EventBuffer::default(),
            watch: MonotonicStopwatch,
            inputs: UgvInputs::default(),
            outputs: UgvOutputs::default(),
            frame: Frame::new(),
            record,
            frame_ok: false,
            realtime,
            period_ns: config.period_ns.max(1),
            deadline: 0,
            started: false,
            base_fault: None,
            last_telemetry: None,
        }
    }

    /// Runs one cycle (no sleeping). Allocation-free, non-blocking, panic-free.
    pub fn cycle(&mut self, ports: &mut impl MessagePorts) {
        let wake = self.clock.now();
        if !self.started {
            self.deadline = wake;
            self.started = true;
        }
        let jitter = wake.saturating_sub(self.deadline);
        let allocs0 = thread_allocations();
        let t0 = self.watch.now_ns();

        // Read.
        self.inputs.now_ns = wake;
        self.inputs.odometry = self.base.read_odometry(wake);
        self.wifi.read_all(wake, &mut self.inputs.wifi);
        ports.receive(&mut self.inputs);
        self.inputs.overrun_streak = if self.realtime {
            self.stats.overrun_streak
        } else {
            0
        };
        self.inputs.base_fault = self.base_fault.take();

        // Tasks.
        self.tasks.process(
            &self.inputs,
            &mut self.outputs,
            &mut self.events,
            &mut self.stats,
            &self.watch,
        );

        // Write.
        if let Err(e) = self.base.command(self.outputs.command, wake) {
            self.base_fault = Some(e.kind());
        }
        ports.publish(&self.outputs);
        if self
            .last_telemetry
            .is_none_or(|t| wake.saturating_sub(t) >= TELEMETRY_PERIOD_NS)
        {
            self.last_telemetry = Some(wake);
            ports.publish_telemetry(&self.telemetry(wake));
        }
        if self.record {
            self.frame_ok = encode_frame(&self.inputs, &self.outputs, &mut self.frame);
        }

        let compute = self.watch.now_ns().saturating_sub(t0);
        let allocs = thread_allocations().saturating_sub(allocs0);
        let missed = jitter.saturating_add(compute) > self.period_ns;
        self.stats.end_cycle(jitter, compute, missed, allocs);
        self.deadline += self.period_ns;
        if self.deadline <= wake {
            // Far behind (a stall): skip the lost periods rather than run a burst of cycles.
            let behind = (wake - self.deadline) / self.period_ns + 1;
            self.deadline += behind * self.period_ns;
        }
    }

    /// Sleeps until the next cycle's deadline (in lock-step: advances the world to it).
    pub fn sleep(&mut self) {
        self.clock.sleep_until(self.deadline);
    }

    fn telemetry(&self, now: Nanos) -> Telemetry {
        Telemetry {
            stamp_ns: now,
            cycles: self.stats.cycles,
            deadline_misses: self.stats.deadline_misses,
            jitter_p99_ns: self.stats.jitter.quantile(0.99),
            compute_max_ns: self.stats.compute.max(),
            alloc_per_cycle_max: self.stats.alloc_per_cycle_max,
            safe_state: self.outputs.state.safe_state,
            reserved: 0,
        }
    }

    /// What a lock-step runner should wait for after this cycle.
    pub fn expectation(&self) -> Expectation {
        Expectation {
            plan_for: self.outputs.plan_request.map(|r| r.seq),
            pong_for: self.outputs.ping.map(|p| p.seq),
            map_epoch: None,
        }
    }

    /// The last cycle's inputs.
    pub fn inputs(&self) -> &UgvInputs {
        &self.inputs
    }

    /// The last cycle's outputs.
    pub fn outputs(&self) -> &UgvOutputs {
        &self.outputs
    }

    /// The last cycle's encoded record frame, when recording.
    pub fn frame(&self) -> Option<&Frame> {
        (self.record && self.frame_ok).then_some(&self.frame)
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
    pub fn tasks(&self) -> &UgvTasks {
        &self.tasks
    }

    /// The clock.
    pub fn clock(&self) -> &C {
        &self.clock
    }

    /// The WiFi adapters.
    pub fn wifi(&self) -> &W {
        &self.wifi
    }

    /// The WiFi adapters, to change them between cycles (a simulator's fault injection).
    pub fn wifi_mut(&mut self) -> &mut W {
        &mut self.wifi
    }

    /// Ends the loop and hands its WiFi adapters back (a mission that changes task sets
    /// between phases keeps the same adapters, their filters and their link state).
    pub fn into_wifi(self) -> W {
        self.wifi
    }

    /// Commands a stop directly (shut-down path, outside the cycle).
    pub fn stop_base(&mut self) {
        let now = self.clock.now();
        let _ = self.base.command(hal::base::VelocityCommand::STOP, now);
    }
}
