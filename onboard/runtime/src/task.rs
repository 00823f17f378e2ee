//! The task model (after Copper's tasks and ros2_control's controllers): a task is built from its
//! own config section at start-up, activated once, stepped every cycle over typed inputs and
//! outputs, and has a safe output the loop falls back to when a step cannot be done.
//!
//! Tasks are dispatched statically: a crate of task kinds gathers them in one enum that
//! implements [`TaskSet`] (see the `tasks` crate's `task_kinds!`), so nothing is boxed and
//! nothing allocates after start-up.

use hal::Nanos;
use serde::Serialize;
use serde::de::DeserializeOwned;
use settings::graph::TaskSpec;
use settings::mission::Goal;
use settings::{MissionConfig, RobotConfig};

use crate::events::{EventBuffer, EventKind};
use crate::graph::GraphError;
use crate::ports::{Io, PortBinder};
use crate::slots::PortId;

/// Why a step could not be done. The loop then writes the task's safe output, logs the fault
/// by task name, and reports [`ipc::SafeReason::TaskFault`] in `loop.health`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fault {
    /// A port could not be reached: wiring the graph check should have refused.
    Port(PortId),
    /// The task cannot compute its outputs, for the reason given.
    Task(&'static str),
}

impl core::fmt::Display for Fault {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Port(p) => write!(f, "port {} unreachable", p.0),
            Self::Task(why) => f.write_str(why),
        }
    }
}

/// What a step knows besides its ports: the time, the cycle, and where events go.
pub struct Context<'e> {
    /// Controller time at the start of the cycle, ns (from the `hal` clock).
    pub now_ns: Nanos,
    /// Cycle number since start.
    pub cycle: u64,
    /// Control period, ns.
    pub period_ns: Nanos,
    pub(crate) source: u16,
    pub(crate) events: &'e mut EventBuffer,
}

impl Context<'_> {
    /// Reports something people should know (logged by name outside the cycle).
    pub fn event(&mut self, kind: EventKind) {
        self.events.push(crate::events::Event {
            at_ns: self.now_ns,
            source: self.source,
            kind,
        });
    }
}

/// What a task may read when it configures itself, besides its own section.
pub struct BuildContext<'a> {
    /// The robot file.
    pub robot: &'a RobotConfig,
    /// The mission, when the graph runs one.
    pub mission: Option<&'a MissionConfig>,
    /// The goals of this run (the mission's, or a phase's such as an RCAMP survey).
    pub goals: &'a [Goal],
    /// Control period, ns.
    pub period_ns: Nanos,
}

/// A key inside a task's section and what is wrong with it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ConfigIssue {
    /// The key inside the section (`lookahead_m`), or the section itself (empty).
    pub key: String,
    /// Why.
    pub reason: String,
}

impl ConfigIssue {
    /// An issue with `key`.
    pub fn new(key: impl Into<String>, reason: impl Into<String>) -> Self {
        Self {
            key: key.into(),
            reason: reason.into(),
        }
    }
}

/// Reads a task's `config` section into `C`, naming the key of the first wrong value.
pub fn read_section<C: DeserializeOwned>(section: &toml::Table) -> Result<C, ConfigIssue> {
    settings::table_into(section.clone()).map_err(|(key, reason)| ConfigIssue {
        key: key.unwrap_or_default(),
        reason,
    })
}

/// One task kind.
pub trait Task: Sized {
    /// The kind's name in robot files.
    const KIND: &'static str;
    /// Everything the task is built from, resolved (recorded, so replay builds the same task).
    type Config: Serialize + DeserializeOwned;

    /// Resolves the task's section and the context into its configuration (start-up; may
    /// allocate).
    fn configure(
        section: &toml::Table,
        ctx: &BuildContext<'_>,
    ) -> Result<Self::Config, ConfigIssue>;

    /// Builds the task and declares its ports (start-up; may allocate).
    fn new(config: &Self::Config, ports: &mut PortBinder<'_>) -> Result<Self, GraphError>;

    /// Once, before the first step, with the first cycle's inputs in place.
    fn activate(&mut self, _cx: &mut Context<'_>, _io: &Io<'_>) {}

    /// One step: never allocates, blocks or panics.
    fn process(&mut self, cx: &mut Context<'_>, io: &Io<'_>) -> Result<(), Fault>;

    /// Writes the outputs that are safe when a step could not be done (a stopped base, braking
    /// robots, no messages).
    fn safe_output(&mut self, cx: &mut Context<'_>, io: &Io<'_>);
}

/// A task built from a spec, with the resolved configuration the record keeps.
pub struct BuiltTask<T> {
    /// The task.
    pub task: T,
    /// Its resolved configuration.
    pub config: serde_json::Value,
}

/// A closed set of task kinds, dispatched statically.
pub trait TaskSet: Sized {
    /// Every kind's name, for errors.
    const KINDS: &'static [&'static str];

    /// Builds the task of `spec.kind` (start-up).
    fn build(
        spec: &TaskSpec,
        ctx: &BuildContext<'_>,
        ports: &mut PortBinder<'_>,
    ) -> Result<BuiltTask<Self>, GraphError>;

    /// Rebuilds a recorded task of `kind` from its resolved configuration (replay).
    fn rebuild(
        kind: &str,
        config: &serde_json::Value,
        ports: &mut PortBinder<'_>,
    ) -> Result<Self, GraphError>;

    /// Dispatches [`Task::activate`].
    fn activate(&mut self, cx: &mut Context<'_>, io: &Io<'_>);

    /// Dispatches [`Task::process`].
    fn process(&mut self, cx: &mut Context<'_>, io: &Io<'_>) -> Result<(), Fault>;

    /// Dispatches [`Task::safe_output`].
    fn safe_output(&mut self, cx: &mut Context<'_>, io: &Io<'_>);
}

/// Builds a `T` from `spec` (used by `TaskSet::build` implementations).
pub fn build_task<T: Task>(
    spec: &TaskSpec,
    ctx: &BuildContext<'_>,
    ports: &mut PortBinder<'_>,
) -> Result<(T, serde_json::Value), GraphError> {
    let key = format!("graph.tasks.{}.config", spec.name);
    let config = T::configure(&spec.config, ctx).map_err(|i| GraphError {
        key: if i.key.is_empty() {
            key.clone()
        } else {
            format!("{key}.{}", i.key)
        },
        reason: i.reason,
    })?;
    let json = serde_json::to_value(&config).map_err(|e| GraphError {
        key: key.clone(),
        reason: format!("cannot be recorded: {e}"),
    })?;
    Ok((T::new(&config, ports)?, json))
}

/// Rebuilds a `T` from a recorded configuration (used by `TaskSet::rebuild` implementations).
pub fn rebuild_task<T: Task>(
    config: &serde_json::Value,
    ports: &mut PortBinder<'_>,
) -> Result<T, GraphError> {
    let c: T::Config = serde_json::from_value(config.clone()).map_err(|e| GraphError {
        key: ports.key().to_string(),
        reason: format!("recorded configuration does not fit this build: {e}"),
    })?;
    T::new(&c, ports)
}

/// Declares the enum of a crate's task kinds and implements [`TaskSet`] for it: static dispatch
/// over every kind, construction by kind name, and rebuilding from a record.
///
/// ```ignore
/// runtime::task_set! {
///     /// Every task kind of the product.
///     pub enum AnyTask {
///         Estimator(StateEstimator),
///         Follower(PathFollower),
///     }
/// }
/// ```
#[macro_export]
macro_rules! task_set {
    ($(#[$m:meta])* $vis:vis enum $name:ident { $($variant:ident($ty:ty)),+ $(,)? }) => {
        $(#[$m])*
        $vis enum $name {
            $(
                #[doc = concat!("A `", stringify!($ty), "`.")]
                $variant($ty),
            )+
        }

        impl $crate::TaskSet for $name {
            const KINDS: &'static [&'static str] = &[$(<$ty as $crate::Task>::KIND),+];

            fn build(
                spec: &$crate::__reexport::settings::graph::TaskSpec,
                ctx: &$crate::BuildContext<'_>,
                ports: &mut $crate::PortBinder<'_>,
            ) -> Result<$crate::task::BuiltTask<Self>, $crate::GraphError> {
                $(
                    if spec.kind == <$ty as $crate::Task>::KIND {
                        let (task, config) = $crate::task::build_task::<$ty>(spec, ctx, ports)?;
                        return Ok($crate::task::BuiltTask { task: Self::$variant(task), config });
                    }
                )+
                Err($crate::GraphError {
                    key: format!("graph.tasks.{}.kind", spec.name),
                    reason: format!(
                        "unknown task kind {:?} (kinds: {})",
                        spec.kind,
                        <Self as $crate::TaskSet>::KINDS.join(", ")
                    ),
                })
            }

            fn rebuild(
                kind: &str,
                config: &$crate::__reexport::serde_json::Value,
                ports: &mut $crate::PortBinder<'_>,
            ) -> Result<Self, $crate::GraphError> {
                $(
                    if kind == <$ty as $crate::Task>::KIND {
                        return $crate::task::rebuild_task::<$ty>(config, ports).map(Self::$variant);
                    }
                )+
                Err($crate::GraphError {
                    key: format!("{}.kind", ports.key()),
                    reason: format!("the record names task kind {kind:?}, which this build lacks"),
                })
            }

            fn activate(&mut self, cx: &mut $crate::Context<'_>, io: &$crate::Io<'_>) {
                match self {
                    $(Self::$variant(t) => <$ty as $crate::Task>::activate(t, cx, io),)+
                }
            }

            fn process(
                &mut self,
                cx: &mut $crate::Context<'_>,
                io: &$crate::Io<'_>,
            ) -> Result<(), $crate::Fault> {
                match self {
                    $(Self::$variant(t) => <$ty as $crate::Task>::process(t, cx, io),)+
                }
            }

            fn safe_output(&mut self, cx: &mut $crate::Context<'_>, io: &$crate::Io<'_>) {
                match self {
                    $(Self::$variant(t) => <$ty as $crate::Task>::safe_output(t, cx, io),)+
                }
            }
        }
    };
}
