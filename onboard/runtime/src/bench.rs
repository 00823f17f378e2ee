//! A bench for task kinds: the tasks of a graph description run in the real loop, and every
//! slot they read that no task makes is an input the test sets between cycles.
//!
//! ```ignore
//! let mut b = TaskBench::<AnyTask>::new(GRAPH, &ctx)?;
//! b.set("base.odometry", Reading::fresh(odo, b.now()));
//! b.step();
//! let cmd: VelocityCommand = b.get("safety.command");
//! ```

use std::any::Any;
use std::collections::BTreeMap;

use hal::{Clock, Nanos};
use settings::graph::GraphSpec;

use crate::control_loop::ControlLoop;
use crate::endpoint::Endpoint;
use crate::events::Event;
use crate::graph::{GraphBuilder, GraphError};
use crate::ports::{Io, PortBinder};
use crate::slots::{PortId, Signal};
use crate::task::{BuildContext, Context, TaskSet};

/// A clock that jumps to whatever it is asked to sleep until.
#[derive(Debug, Clone, Copy, Default)]
pub struct StepClock(pub Nanos);

impl Clock for StepClock {
    fn now(&self) -> Nanos {
        self.0
    }

    fn sleep_until(&mut self, deadline: Nanos) {
        self.0 = self.0.max(deadline);
    }
}

/// Makes the bench's inputs, marking them written every cycle.
struct Inputs(Vec<PortId>);

impl Endpoint for Inputs {
    fn name(&self) -> &str {
        "bench"
    }
    fn read(&mut self, _: &mut Context<'_>, io: &Io<'_>) {
        for p in &self.0 {
            io.touch(*p);
        }
    }
    fn write(&mut self, _: &mut Context<'_>, _: &Io<'_>) {}
    fn safe_state(&mut self, _: Nanos) {}
    fn as_any_mut(&mut self) -> &mut dyn Any {
        self
    }
}

/// The bench.
pub struct TaskBench<T: TaskSet> {
    lp: ControlLoop<StepClock, T>,
    events: Vec<Event>,
}

impl<T: TaskSet> TaskBench<T> {
    /// Builds the tasks of `graph` (TOML of a `[graph]` section: its `tasks`) in `ctx`.
    pub fn new(graph: &str, ctx: &BuildContext<'_>) -> Result<Self, GraphError> {
        let spec: GraphSpec = toml::from_str(graph).map_err(|e| GraphError {
            key: "graph".into(),
            reason: e.to_string(),
        })?;
        Self::from_spec(&spec, ctx)
    }

    /// Builds the tasks of `spec` in `ctx`; the loop's own slots (`loop.health`) are inputs
    /// too.
    pub fn from_spec(spec: &GraphSpec, ctx: &BuildContext<'_>) -> Result<Self, GraphError> {
        let mut b = GraphBuilder::<T>::bare(ctx.period_ns);
        for t in &spec.tasks {
            b.add_task(t, ctx)?;
        }
        let missing = b.unproduced_inputs();
        b.add_endpoint(
            "bench",
            "bench".into(),
            &BTreeMap::new(),
            |p: &mut PortBinder<'_>| {
                Ok(Box::new(Inputs(
                    missing.iter().map(|s| p.untyped_output(s)).collect(),
                )))
            },
        )?;
        let graph = b.finish()?;
        let lp = ControlLoop::new(StepClock(0), graph, false).map_err(|e| GraphError {
            key: "bench".into(),
            reason: e.to_string(),
        })?;
        Ok(Self {
            lp,
            events: Vec::new(),
        })
    }

    /// Sets input (or any slot) `slot` for the next cycle.
    ///
    /// # Panics
    /// When there is no such slot of type `S` (a test bug).
    #[allow(clippy::panic)]
    pub fn set<S: Signal>(&mut self, slot: &str, value: S) {
        let r = self.lp.slot::<S>(slot).unwrap_or_else(|e| panic!("{e}"));
        self.lp.slots().write(r, value);
    }

    /// The value of slot `slot`.
    ///
    /// # Panics
    /// When there is no such slot of type `S` (a test bug).
    #[allow(clippy::panic)]
    pub fn get<S: Signal>(&self, slot: &str) -> S {
        let r = self.lp.slot::<S>(slot).unwrap_or_else(|e| panic!("{e}"));
        self.lp
            .read(r)
            .map(|v| *v)
            .unwrap_or_else(|| panic!("{slot} busy"))
    }

    /// Runs one cycle, then advances the clock one period.
    pub fn step(&mut self) {
        self.lp.cycle();
        self.events.extend_from_slice(self.lp.events().as_slice());
        self.lp.log_events();
        self.lp.sleep();
    }

    /// The time the next cycle runs at, ns.
    pub fn now(&self) -> Nanos {
        self.lp.clock().now()
    }

    /// Every event so far.
    pub fn events(&self) -> &[Event] {
        &self.events
    }

    /// The loop (statistics, slots).
    pub fn control_loop(&self) -> &ControlLoop<StepClock, T> {
        &self.lp
    }
}
