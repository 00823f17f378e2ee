//! The setpoint feed: the trajectory thread beside the loop, and its endpoint in the loop
//! (device kind `setpoint_feed`, slots `<name>.frame` and `<name>.due`).
//!
//! The thread receives the timed plan (in a mission: an iceoryx2 subscriber on the thread's own
//! node), runs Ruckig segment by segment ([`super::trajectory::generate`]) and pushes one
//! fixed-size [`SetpointFrame`] per control period into a wait-free queue, staying at most
//! [`FEED_CAPACITY`] periods ahead. The endpoint takes the frame due in each cycle: frame k
//! applies k periods after the first frame arrived; frames a late cycle skipped are dropped (at
//! most the queue's length, so bounded). Popping copies a frame and wakes the producer: no
//! allocation, no lock.

use std::any::Any;
use std::sync::atomic::{AtomicU8, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use hal::Nanos;
use ipc::helper::{Helper, Step, StopRequest};
use ipc::{FormationPlan, START_ON_ARRIVAL, formation_status};
use rtrb::{Consumer, Producer, RingBuffer};
use runtime::ipc_ports::IpcSetup;
use runtime::{Context, Endpoint, GraphError, Io, Output, PortBinder};

use super::SetpointFrame;
use super::trajectory::{SetpointLimits, TimedPath, generate, knots};

/// Frames the thread may run ahead of the loop (2.56 s at 100 Hz).
pub const FEED_CAPACITY: usize = 256;

/// What the trajectory thread needs to know.
#[derive(Debug, Clone, PartialEq)]
pub struct FeedConfig {
    /// Control period, s.
    pub period_s: f64,
    /// Formation offsets d_i, m.
    pub offsets: Vec<[f64; 2]>,
    /// Setpoint limits.
    pub limits: SetpointLimits,
    /// Only a plan answering this request is taken.
    pub request_seq: u64,
    /// One robot of a distributed team: the thread makes every slot's setpoints (so that each
    /// robot's segments are synchronised exactly as the team's, without exchanging them) and
    /// the frames carry slot `member` alone, as slot 0 of a one-robot graph. `None`: every slot.
    pub member: Option<usize>,
}

/// Where the feed is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FeedState {
    /// No plan yet.
    Waiting,
    /// Frames are being produced.
    Streaming,
    /// Every frame has been made (the last may still be queued).
    Finished,
    /// The plan was refused or Ruckig failed; see [`SetpointFeed::error`].
    Failed,
}

impl FeedState {
    fn from_u8(v: u8) -> Self {
        match v {
            1 => Self::Streaming,
            2 => Self::Finished,
            3 => Self::Failed,
            _ => Self::Waiting,
        }
    }

    fn to_u8(self) -> u8 {
        match self {
            Self::Waiting => 0,
            Self::Streaming => 1,
            Self::Finished => 2,
            Self::Failed => 3,
        }
    }
}

struct Shared {
    state: AtomicU8,
    produced: AtomicU64,
    /// The plan's common start time, controller time, ns ([`START_ON_ARRIVAL`]: the first
    /// frame's cycle). Set before the first frame is queued, so the loop sees it with the frame.
    start_at_ns: AtomicU64,
    path: Mutex<Option<TimedPath>>,
    error: Mutex<Option<String>>,
}

impl Shared {
    fn set_state(&self, s: FeedState) {
        self.state.store(s.to_u8(), Ordering::Release);
    }

    fn fail(&self, why: String) {
        log::error!("formation trajectory: {why}");
        if let Ok(mut e) = self.error.lock() {
            *e = Some(why);
        }
        self.set_state(FeedState::Failed);
    }
}

/// Where the thread's plans come from: polled until a plan answering the request arrives.
pub type PlanSource = Box<dyn FnMut() -> Option<FormationPlan>>;

/// Plans from the formation planner over iceoryx2, on a node of the thread's own.
pub fn ipc_plans(setup: IpcSetup) -> impl FnOnce() -> Result<PlanSource, String> + Send {
    move || {
        let node = ipc::open_node(
            &format!("formation-trajectory-{}", std::process::id()),
            setup.config.as_deref(),
        )
        .map_err(|e| e.to_string())?;
        let plans = ipc::catalogue::FORMATION_PLAN
            .subscriber(&node, &setup.namespace, &setup.robot)
            .map_err(|e| e.to_string())?;
        Ok(Box::new(move || {
            // The node lives as long as the subscriber.
            let _ = &node;
            match plans.receive() {
                Ok(Some(s)) => Some(*s),
                _ => None,
            }
        }) as PlanSource)
    }
}

/// The thread's state.
struct Producing {
    source: PlanSource,
    queue: Producer<SetpointFrame>,
    config: FeedConfig,
    shared: Arc<Shared>,
}

impl Producing {
    /// One step: wait for the plan; once it is here, stream every frame (this step returns when
    /// the last frame is queued, the plan is refused, or a stop is asked for).
    fn step(&mut self, stop: &StopRequest) -> Step {
        if stop.requested() {
            return Step::Done;
        }
        let plan = match (self.source)() {
            Some(p) if p.request_seq == self.config.request_seq => p,
            Some(p) => {
                log::warn!(
                    "formation trajectory: ignoring plan {} for request {} (waiting for {})",
                    p.plan_seq,
                    p.request_seq,
                    self.config.request_seq
                );
                return Step::Busy;
            }
            None => return Step::Idle(Duration::from_micros(200)),
        };
        self.stream(&plan, stop);
        Step::Done
    }

    fn stream(&mut self, plan: &FormationPlan, stop: &StopRequest) {
        let shared = &self.shared;
        if plan.status != formation_status::OK || plan.len < 2 {
            shared.fail(format!(
                "the formation planner answered status {} with {} states",
                plan.status, plan.len
            ));
            return;
        }
        let path = TimedPath::from_plan(plan);
        if path.poses.iter().flatten().any(|v| !v.is_finite())
            || path
                .t_s
                .windows(2)
                .any(|w| w[1].partial_cmp(&w[0]) != Some(std::cmp::Ordering::Greater))
        {
            shared
                .fail("the plan has non-finite states or time stamps that do not increase".into());
            return;
        }
        if let Ok(mut p) = shared.path.lock() {
            *p = Some(path.clone());
        }
        shared.start_at_ns.store(plan.start_ns, Ordering::Release);
        let kn = knots(&path, &self.config.offsets, &self.config.limits);
        log::info!(
            "formation trajectory: plan {} with {} states over {:.1} s accepted",
            plan.plan_seq,
            plan.len,
            path.duration_s()
        );
        shared.set_state(FeedState::Streaming);
        let queue = &mut self.queue;
        let member = self.config.member;
        let result = generate(
            &kn,
            self.config.period_s,
            &self.config.limits,
            |mut frame| {
                if let Some(i) = member
                    && let Some(&own) = frame.setpoints.get(i)
                {
                    frame.setpoints[0] = own;
                }
                if frame.last {
                    // Before the last frame becomes visible: a loop that has taken it sees the
                    // feed finished, never still streaming.
                    shared.set_state(FeedState::Finished);
                }
                loop {
                    match queue.push(frame) {
                        Ok(()) => {
                            shared.produced.fetch_add(1, Ordering::Release);
                            return true;
                        }
                        Err(_) => {
                            if stop.requested() {
                                return false;
                            }
                            // Woken by the loop's pop; the timeout only bounds a lost wake-up.
                            std::thread::park_timeout(Duration::from_millis(2));
                        }
                    }
                }
            },
        );
        match result {
            Ok(n) => log::info!("formation trajectory: {n} setpoint frames produced"),
            Err(e) => shared.fail(e),
        }
    }
}

/// The feed's endpoint in the loop.
pub struct SetpointFeed {
    name: String,
    queue: Consumer<SetpointFrame>,
    helper: Helper,
    shared: Arc<Shared>,
    frame_out: Output<Option<SetpointFrame>>,
    due_out: Output<bool>,
    period_ns: Nanos,
    motion_start_ns: Option<Nanos>,
    next_index: u64,
    feed_ended: bool,
}

impl SetpointFeed {
    /// Starts the trajectory thread, whose plans come from `plans` (built on the thread), and
    /// binds the endpoint as device `ports.producer()` (start-up).
    pub fn bind<F>(
        config: FeedConfig,
        plans: F,
        ports: &mut PortBinder<'_>,
    ) -> Result<Self, GraphError>
    where
        F: FnOnce() -> Result<PlanSource, String> + Send + 'static,
    {
        let (producer, queue) = RingBuffer::<SetpointFrame>::new(FEED_CAPACITY);
        let shared = Arc::new(Shared {
            state: AtomicU8::new(0),
            produced: AtomicU64::new(0),
            start_at_ns: AtomicU64::new(START_ON_ARRIVAL),
            path: Mutex::new(None),
            error: Mutex::new(None),
        });
        let period_ns = hal::clock::secs_to_nanos(config.period_s).max(1);
        let sh = shared.clone();
        let helper = Helper::spawn(
            "formation-trajectory",
            move || {
                Ok(Producing {
                    source: plans()?,
                    queue: producer,
                    config,
                    shared: sh,
                })
            },
            |p: &mut Producing, stop: &StopRequest| p.step(stop),
        )
        .map_err(|reason| GraphError {
            key: format!("{}.kind", ports.key()),
            reason,
        })?;
        Ok(Self {
            name: ports.producer().to_string(),
            queue,
            helper,
            shared,
            frame_out: ports.output("frame"),
            due_out: ports.output("due"),
            period_ns,
            motion_start_ns: None,
            next_index: 0,
            feed_ended: false,
        })
    }

    /// Where the feed is.
    pub fn state(&self) -> FeedState {
        FeedState::from_u8(self.shared.state.load(Ordering::Acquire))
    }

    /// Frames produced so far.
    pub fn produced(&self) -> u64 {
        self.shared.produced.load(Ordering::Acquire)
    }

    /// Frames queued now.
    pub fn queued(&self) -> usize {
        self.queue.slots()
    }

    /// When the motion started, controller time, ns: the cycle that took the first setpoint
    /// frame, or the plan's common start time when it has one.
    pub fn motion_start_ns(&self) -> Option<Nanos> {
        self.motion_start_ns
    }

    /// Outside the cycle (lock-step, world frozen): waits up to `timeout` of wall time until a
    /// frame is queued or the feed has finished or failed; false on timeout.
    pub fn wait_ready(&self, timeout: Duration) -> bool {
        let start = Instant::now();
        loop {
            if !self.queue.is_empty()
                || matches!(self.state(), FeedState::Finished | FeedState::Failed)
            {
                return true;
            }
            if start.elapsed() >= timeout {
                return false;
            }
            self.helper.wake();
            std::thread::sleep(Duration::from_micros(20));
        }
    }

    /// The accepted plan's knots (outside the cycle: clones).
    pub fn path(&self) -> Option<TimedPath> {
        self.shared.path.lock().ok().and_then(|p| p.clone())
    }

    /// Why the feed failed.
    pub fn error(&self) -> Option<String> {
        self.shared.error.lock().ok().and_then(|e| e.clone())
    }

    /// The next frame, if the thread has made it (lock-free, no allocation); wakes the thread
    /// so that it refills the queue. The endpoint's `read` takes frames this way.
    pub fn pop(&mut self) -> Option<SetpointFrame> {
        let f = self.queue.pop().ok();
        if f.is_some() {
            self.helper.wake();
        }
        f
    }
}

impl Endpoint for SetpointFeed {
    fn name(&self) -> &str {
        &self.name
    }

    fn read(&mut self, cx: &mut Context<'_>, io: &Io<'_>) {
        let now = cx.now_ns;
        let mut frame = None;
        if self.motion_start_ns.is_none() && !self.feed_ended && !self.queue.is_empty() {
            // A plan with a common start: nothing moves before it, and from it frame k is due k
            // periods later however late this loop took the first (a late robot catches up
            // with the team instead of lagging behind it).
            let start_at = self.shared.start_at_ns.load(Ordering::Acquire);
            if start_at != START_ON_ARRIVAL {
                if now < start_at {
                    let _ = io.write(self.frame_out, None);
                    let _ = io.write(self.due_out, false);
                    return;
                }
                self.motion_start_ns = Some(start_at);
            }
        }
        let due_now = self.motion_start_ns.is_some() && !self.feed_ended;
        if !self.feed_ended {
            let due = self
                .motion_start_ns
                .map_or(0, |t0| now.saturating_sub(t0) / self.period_ns);
            for _ in 0..FEED_CAPACITY {
                if self.motion_start_ns.is_some() && self.next_index > due {
                    break;
                }
                let Some(f) = self.pop() else {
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
                    frame = Some(f);
                    break;
                }
            }
        }
        let _ = io.write(self.frame_out, frame);
        let _ = io.write(self.due_out, due_now);
    }

    fn write(&mut self, _: &mut Context<'_>, _: &Io<'_>) {}

    fn safe_state(&mut self, _now: Nanos) {}

    fn deactivate(&mut self, _now: Nanos) {
        self.helper.stop();
    }

    fn as_any_mut(&mut self) -> &mut dyn Any {
        self
    }
}
