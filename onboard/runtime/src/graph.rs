//! Building a task graph: every task, endpoint and loop port declares its ports; the builder
//! checks that each input has a producer of the same type and that tasks do not depend on each
//! other in a circle, creates the slots, and orders the tasks (dependencies first, ties in the
//! order written). Every error names the key of the robot file it is about.

use std::collections::BTreeMap;

use hal::Nanos;
use ipc::Telemetry;
use serde::{Deserialize, Serialize};
use settings::graph::{SlotBinding, TaskSpec};

use crate::endpoint::Endpoint;
use crate::health::LoopHealth;
use crate::ports::{Declarations, Output, Owner, PortBinder};
use crate::slots::{SlotType, Slots};
use crate::task::{BuildContext, TaskSet};

/// A graph that cannot run: which key, and why.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("key `{key}`: {reason}")]
pub struct GraphError {
    /// The robot file's key (`graph.tasks.safety.inputs.command`).
    pub key: String,
    /// Why.
    pub reason: String,
}

/// A task as the record describes it: enough to build the same task again.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TaskRecord {
    /// Name.
    pub name: String,
    /// Kind.
    pub kind: String,
    /// Runs every n-th cycle.
    pub rate_divisor: u32,
    /// Budget, ns.
    pub budget_ns: Nanos,
    /// Input bindings.
    pub inputs: BTreeMap<String, SlotBinding>,
    /// Resolved configuration.
    pub config: serde_json::Value,
}

/// A slot at the edge of the graph, as the record describes it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct EdgeSlot {
    /// `producer.port`.
    pub slot: String,
    /// Its Rust type (checked on replay: a record of another build is refused).
    pub ty: String,
}

/// What a record needs to run the same tasks again.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GraphDescription {
    /// Control period, ns.
    pub period_ns: Nanos,
    /// The tasks, in run order.
    pub tasks: Vec<TaskRecord>,
    /// The recorded sources: every slot a device, a service or the loop filled.
    pub sources: Vec<EdgeSlot>,
    /// The compared sinks: every slot a device or a publisher took.
    pub sinks: Vec<EdgeSlot>,
}

/// One task in the schedule.
pub(crate) struct Scheduled<T> {
    pub name: String,
    pub divisor: u32,
    pub budget_ns: Nanos,
    pub task: T,
}

/// The loop's own ports.
pub(crate) struct LoopPorts {
    pub health: Output<LoopHealth>,
    pub telemetry: Output<Option<Telemetry>>,
}

/// What a built graph knows besides its slots, tasks and endpoints.
pub(crate) struct GraphMeta {
    pub loop_ports: Option<LoopPorts>,
    /// Slots the loop records at the start of a cycle (what was read).
    pub sources: Vec<usize>,
    /// Slots the loop records at the end of a cycle (what was written); replay compares them.
    pub sinks: Vec<usize>,
    /// Task names in run order, then endpoint names, then `loop`: what events' sources index.
    pub names: Vec<String>,
    pub description: GraphDescription,
}

/// A built graph: slots, endpoints, and tasks in run order.
pub struct Graph<T> {
    pub(crate) slots: Slots,
    pub(crate) tasks: Vec<Scheduled<T>>,
    pub(crate) endpoints: Vec<Box<dyn Endpoint>>,
    pub(crate) meta: GraphMeta,
}

impl<T> Graph<T> {
    /// Task names in run order, then endpoint names, then `loop`: what events' sources index.
    pub fn source_names(&self) -> &[String] {
        &self.meta.names
    }

    /// The task names in run order.
    pub fn task_names(&self) -> Vec<&str> {
        self.tasks.iter().map(|t| t.name.as_str()).collect()
    }

    /// The slots.
    pub fn slots(&self) -> &Slots {
        &self.slots
    }

    /// The record's description of this graph.
    pub fn description(&self) -> &GraphDescription {
        &self.meta.description
    }
}

struct PendingTask<T> {
    record: TaskRecord,
    task: T,
}

/// Builds a [`Graph`] (start-up: allocates).
pub struct GraphBuilder<T> {
    decls: Declarations,
    endpoints: Vec<Box<dyn Endpoint>>,
    tasks: Vec<PendingTask<T>>,
    loop_ports: Option<LoopPorts>,
    period_ns: Nanos,
}

/// The slot of the loop's health (overrun streak, task faults).
pub const LOOP_HEALTH: &str = "loop.health";

/// The slot of the loop's telemetry (about once a second).
pub const LOOP_TELEMETRY: &str = "loop.telemetry";

impl<T: TaskSet> GraphBuilder<T> {
    /// A builder for a loop of period `period_ns`, with the loop's own slots `loop.health` and
    /// `loop.telemetry`.
    pub fn new(period_ns: Nanos) -> Self {
        let mut b = Self::bare(period_ns);
        let empty = BTreeMap::new();
        let mut p = PortBinder::new(
            &mut b.decls,
            Owner::Loop,
            settings::graph::LOOP_PRODUCER,
            "loop".into(),
            &empty,
        );
        let health = p.output::<LoopHealth>("health");
        let telemetry = p.output::<Option<Telemetry>>("telemetry");
        b.loop_ports = Some(LoopPorts { health, telemetry });
        b
    }

    /// A builder without the loop's own slots (replay: the record provides them).
    pub(crate) fn bare(period_ns: Nanos) -> Self {
        Self {
            decls: Declarations::default(),
            endpoints: Vec::new(),
            tasks: Vec::new(),
            loop_ports: None,
            period_ns,
        }
    }

    /// Adds an endpoint named `name` whose input bindings are `inputs`; `make` declares its
    /// ports and builds it. `key` names it in errors (`graph.devices.base`).
    pub fn add_endpoint(
        &mut self,
        name: &str,
        key: String,
        inputs: &BTreeMap<String, SlotBinding>,
        make: impl FnOnce(&mut PortBinder<'_>) -> Result<Box<dyn Endpoint>, GraphError>,
    ) -> Result<(), GraphError> {
        let owner = Owner::Endpoint(self.endpoints.len());
        let mut p = PortBinder::new(&mut self.decls, owner, name, key, inputs);
        let e = make(&mut p)?;
        p.finish()?;
        self.endpoints.push(e);
        Ok(())
    }

    /// Adds the task `spec`.
    pub fn add_task(&mut self, spec: &TaskSpec, ctx: &BuildContext<'_>) -> Result<(), GraphError> {
        let owner = Owner::Task(self.tasks.len());
        let key = settings::graph::GraphSpec::task_key(&spec.name);
        let mut p = PortBinder::new(&mut self.decls, owner, &spec.name, key, &spec.inputs);
        let built = T::build(spec, ctx, &mut p)?;
        p.finish()?;
        self.tasks.push(PendingTask {
            record: TaskRecord {
                name: spec.name.clone(),
                kind: spec.kind.clone(),
                rate_divisor: spec.rate_divisor.max(1),
                budget_ns: (spec.budget_us * 1e3).round() as Nanos,
                inputs: spec.inputs.clone(),
                config: built.config,
            },
            task: built.task,
        });
        Ok(())
    }

    /// Adds a task as a record describes it (replay).
    pub(crate) fn add_recorded_task(&mut self, r: &TaskRecord) -> Result<(), GraphError> {
        let owner = Owner::Task(self.tasks.len());
        let key = settings::graph::GraphSpec::task_key(&r.name);
        let mut p = PortBinder::new(&mut self.decls, owner, &r.name, key, &r.inputs);
        let task = T::rebuild(&r.kind, &r.config, &mut p)?;
        p.finish()?;
        self.tasks.push(PendingTask {
            record: r.clone(),
            task,
        });
        Ok(())
    }

    /// The slots some input reads that nothing declared so far makes (a test bench provides
    /// them).
    pub fn unproduced_inputs(&self) -> Vec<String> {
        let mut out: Vec<String> = Vec::new();
        for i in &self.decls.inputs {
            if !self.decls.outputs.iter().any(|o| o.slot == i.slot) && !out.contains(&i.slot) {
                out.push(i.slot.clone());
            }
        }
        out
    }

    /// Checks the graph, creates its slots and orders its tasks.
    pub fn finish(self) -> Result<Graph<T>, GraphError> {
        let decls = self.decls;
        let mut producer: BTreeMap<&str, usize> = BTreeMap::new();
        for (i, o) in decls.outputs.iter().enumerate() {
            if producer.insert(o.slot.as_str(), i).is_some() {
                return Err(GraphError {
                    key: o.key.clone(),
                    reason: format!("the slot {:?} is declared twice", o.slot),
                });
            }
        }
        // Resolve every input to its producer and every slot's type.
        let mut types: Vec<Option<SlotType>> = decls.outputs.iter().map(|o| o.ty).collect();
        let mut input_producer = Vec::with_capacity(decls.inputs.len());
        for inp in &decls.inputs {
            let Some(&p) = producer.get(inp.slot.as_str()) else {
                let known: Vec<&str> = producer.keys().copied().collect();
                return Err(GraphError {
                    key: inp.key.clone(),
                    reason: format!(
                        "no producer: nothing makes the slot {:?} (slots: {})",
                        inp.slot,
                        known.join(", ")
                    ),
                });
            };
            match (types[p], inp.ty) {
                (Some(have), Some(want)) if have != want => {
                    return Err(GraphError {
                        key: inp.key.clone(),
                        reason: format!(
                            "type mismatch: this input reads {}, but {:?} holds {}",
                            want.name, inp.slot, have.name
                        ),
                    });
                }
                (None, Some(want)) => types[p] = Some(want),
                _ => {}
            }
            if let (Owner::Task(a), Owner::Task(b)) = (decls.outputs[p].owner, inp.owner)
                && a == b
            {
                return Err(GraphError {
                    key: inp.key.clone(),
                    reason: format!("reads {:?}, its own output", inp.slot),
                });
            }
            input_producer.push(p);
        }
        let order = task_order(&decls, &input_producer, self.tasks.len())?;

        let mut slots = Slots::new();
        let mut slot_of_output = vec![None; decls.outputs.len()];
        for (i, o) in decls.outputs.iter().enumerate() {
            if let Some(ty) = types[i] {
                let s = slots.add(&o.slot, ty);
                slots.bind_port(o.port, s);
                slot_of_output[i] = Some(s);
            }
        }
        // Telemetry (the loop's wall-clock statistics) is the one slot not recorded: no task
        // reads it, and it would make the records of two runs of one seed differ.
        let recorded = |o: &crate::ports::OutputDecl| o.slot != LOOP_TELEMETRY;
        let mut sinks = Vec::new();
        for (inp, &p) in decls.inputs.iter().zip(&input_producer) {
            if let Some(s) = slot_of_output[p] {
                slots.bind_port(inp.port, s);
                if matches!(inp.owner, Owner::Endpoint(_))
                    && recorded(&decls.outputs[p])
                    && !sinks.contains(&s)
                {
                    sinks.push(s);
                }
            }
        }
        let sources: Vec<usize> = decls
            .outputs
            .iter()
            .zip(&slot_of_output)
            .filter(|(o, _)| !matches!(o.owner, Owner::Task(_)) && recorded(o))
            .filter_map(|(_, s)| *s)
            .collect();

        let mut pending: Vec<Option<PendingTask<T>>> = self.tasks.into_iter().map(Some).collect();
        let mut tasks = Vec::with_capacity(pending.len());
        let mut records = Vec::with_capacity(pending.len());
        for i in order {
            if let Some(p) = pending[i].take() {
                records.push(p.record.clone());
                tasks.push(Scheduled {
                    name: p.record.name,
                    divisor: p.record.rate_divisor,
                    budget_ns: p.record.budget_ns,
                    task: p.task,
                });
            }
        }
        let mut names: Vec<String> = tasks.iter().map(|t| t.name.clone()).collect();
        names.extend(self.endpoints.iter().map(|e| e.name().to_string()));
        names.push("loop".into());
        let edge = |s: &usize| EdgeSlot {
            slot: slots.infos()[*s].name.clone(),
            ty: slots.infos()[*s].ty.name.to_string(),
        };
        let description = GraphDescription {
            period_ns: self.period_ns,
            tasks: records,
            sources: sources.iter().map(edge).collect(),
            sinks: sinks.iter().map(edge).collect(),
        };
        Ok(Graph {
            slots,
            tasks,
            endpoints: self.endpoints,
            meta: GraphMeta {
                loop_ports: self.loop_ports,
                sources,
                sinks,
                names,
                description,
            },
        })
    }
}

/// Tasks ordered so that every producer runs before its consumers; among tasks free to run, the
/// one written first. A circle of dependencies is refused, naming a task on it.
fn task_order(
    decls: &Declarations,
    input_producer: &[usize],
    n: usize,
) -> Result<Vec<usize>, GraphError> {
    let mut deps: Vec<Vec<usize>> = vec![Vec::new(); n];
    for (inp, &p) in decls.inputs.iter().zip(input_producer) {
        if let (Owner::Task(from), Owner::Task(to)) = (decls.outputs[p].owner, inp.owner)
            && !deps[to].contains(&from)
        {
            deps[to].push(from);
        }
    }
    let mut done = vec![false; n];
    let mut order = Vec::with_capacity(n);
    while order.len() < n {
        let next = (0..n).find(|&t| !done[t] && deps[t].iter().all(|&d| done[d]));
        match next {
            Some(t) => {
                done[t] = true;
                order.push(t);
            }
            None => {
                let stuck = (0..n).find(|&t| !done[t]).unwrap_or(0);
                let key = decls
                    .inputs
                    .iter()
                    .zip(input_producer)
                    .find(|(inp, p)| {
                        inp.owner == Owner::Task(stuck)
                            && matches!(decls.outputs[**p].owner, Owner::Task(f) if !done[f])
                    })
                    .map_or_else(
                        || format!("graph.tasks[{stuck}]"),
                        |(inp, _)| inp.key.clone(),
                    );
                return Err(GraphError {
                    key,
                    reason: "the tasks depend on each other in a circle".into(),
                });
            }
        }
    }
    Ok(order)
}
