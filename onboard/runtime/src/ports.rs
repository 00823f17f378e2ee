//! Typed ports: how a task (or a device, or an iceoryx2 endpoint) declares what it reads and
//! writes at start-up, and reaches it in every cycle.
//!
//! At construction a task asks its [`PortBinder`] for its inputs by port name (the robot file's
//! `inputs = { port = "producer.port" }`) and for its outputs (`<task>.<port>`), and keeps the
//! returned handles. They are plain indices: the graph resolves them to slots after every
//! producer and consumer has declared itself, checking that each input has a producer of the
//! same type. In a cycle the task reaches its slots through an [`Io`].

use std::cell::{Ref, RefMut};
use std::collections::BTreeMap;
use std::marker::PhantomData;

use settings::graph::SlotBinding;

use crate::graph::GraphError;
use crate::slots::{PortId, Signal, SlotType, Slots};
use crate::task::Fault;

/// A port that reads one slot of type `T`.
#[derive(Debug)]
pub struct Input<T> {
    pub(crate) port: PortId,
    ty: PhantomData<fn() -> T>,
}

/// A port that writes the slot `<owner>.<port>` of type `T`.
#[derive(Debug)]
pub struct Output<T> {
    pub(crate) port: PortId,
    ty: PhantomData<fn() -> T>,
}

/// A port that reads several slots of type `T`, in order (one per robot of a team, say).
#[derive(Debug, Clone)]
pub struct InputList<T> {
    ports: Vec<PortId>,
    ty: PhantomData<fn() -> T>,
}

macro_rules! copy_handle {
    ($t:ident) => {
        impl<T> Clone for $t<T> {
            fn clone(&self) -> Self {
                *self
            }
        }
        impl<T> Copy for $t<T> {}
    };
}
copy_handle!(Input);
copy_handle!(Output);

impl<T> InputList<T> {
    /// How many slots the list reads.
    pub fn len(&self) -> usize {
        self.ports.len()
    }

    /// True for an empty list.
    pub fn is_empty(&self) -> bool {
        self.ports.is_empty()
    }
}

/// Who declared a port.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Owner {
    /// The loop itself (`loop.*`).
    Loop,
    /// Endpoint `i` (a device, the iceoryx2 endpoints, a feed).
    Endpoint(usize),
    /// Task `i`, in declaration order.
    Task(usize),
}

/// A declared output: the slot it makes.
pub(crate) struct OutputDecl {
    pub port: PortId,
    pub slot: String,
    /// `None` for a recorded source in replay, whose type comes from its consumers.
    pub ty: Option<SlotType>,
    pub owner: Owner,
    pub key: String,
}

/// A declared input: the slot it reads.
pub(crate) struct InputDecl {
    pub port: PortId,
    pub slot: String,
    /// `None` for a compared sink in replay, whose type comes from its producer.
    pub ty: Option<SlotType>,
    pub owner: Owner,
    pub key: String,
}

/// Every port declared so far.
#[derive(Default)]
pub(crate) struct Declarations {
    pub outputs: Vec<OutputDecl>,
    pub inputs: Vec<InputDecl>,
    next: u32,
}

impl Declarations {
    fn next_port(&mut self) -> PortId {
        self.next += 1;
        PortId(self.next - 1)
    }
}

/// Declares the ports of one task, device or endpoint (start-up).
pub struct PortBinder<'a> {
    decls: &'a mut Declarations,
    owner: Owner,
    producer: String,
    key: String,
    bindings: &'a BTreeMap<String, SlotBinding>,
    used: Vec<String>,
}

impl<'a> PortBinder<'a> {
    pub(crate) fn new(
        decls: &'a mut Declarations,
        owner: Owner,
        producer: &str,
        key: String,
        bindings: &'a BTreeMap<String, SlotBinding>,
    ) -> Self {
        Self {
            decls,
            owner,
            producer: producer.to_string(),
            key,
            bindings,
            used: Vec::new(),
        }
    }

    /// The name outputs are prefixed with.
    pub fn producer(&self) -> &str {
        &self.producer
    }

    /// The key errors name (`graph.tasks.<name>`).
    pub fn key(&self) -> &str {
        &self.key
    }

    fn binding(&mut self, port: &str) -> Result<&'a SlotBinding, GraphError> {
        let b = self.bindings.get(port).ok_or_else(|| GraphError {
            key: format!("{}.inputs.{port}", self.key),
            reason: "missing: this input must name the slot it reads".into(),
        })?;
        self.used.push(port.to_string());
        Ok(b)
    }

    fn declare_input(&mut self, slot: &str, port: &str, ty: Option<SlotType>) -> PortId {
        let id = self.decls.next_port();
        self.decls.inputs.push(InputDecl {
            port: id,
            slot: slot.to_string(),
            ty,
            owner: self.owner,
            key: format!("{}.inputs.{port}", self.key),
        });
        id
    }

    /// The input `port`, which must name one slot of type `T`.
    pub fn input<T: Signal>(&mut self, port: &str) -> Result<Input<T>, GraphError> {
        match self.binding(port)? {
            SlotBinding::One(slot) => Ok(Input {
                port: self.declare_input(slot, port, Some(SlotType::of::<T>())),
                ty: PhantomData,
            }),
            SlotBinding::Many(_) => Err(GraphError {
                key: format!("{}.inputs.{port}", self.key),
                reason: "takes one slot, not a list".into(),
            }),
        }
    }

    /// The input `port` if the robot file binds it; `None` otherwise.
    pub fn optional_input<T: Signal>(
        &mut self,
        port: &str,
    ) -> Result<Option<Input<T>>, GraphError> {
        if self.bindings.contains_key(port) {
            self.input(port).map(Some)
        } else {
            Ok(None)
        }
    }

    /// The list input `port`: one or more slots of type `T`.
    pub fn input_list<T: Signal>(&mut self, port: &str) -> Result<InputList<T>, GraphError> {
        let names = self.binding(port)?.names().to_vec();
        let ports = names
            .iter()
            .map(|slot| self.declare_input(slot, port, Some(SlotType::of::<T>())))
            .collect();
        Ok(InputList {
            ports,
            ty: PhantomData,
        })
    }

    /// An input not named in the robot file's `inputs` but elsewhere (a publication's `slot`):
    /// it reads `slot`, and errors name `key`.
    pub fn input_at<T: Signal>(&mut self, key: String, slot: &str) -> Input<T> {
        let id = self.decls.next_port();
        self.decls.inputs.push(InputDecl {
            port: id,
            slot: slot.to_string(),
            ty: Some(SlotType::of::<T>()),
            owner: self.owner,
            key,
        });
        Input {
            port: id,
            ty: PhantomData,
        }
    }

    /// An input of slot `slot` of a type its producer decides (replay's compared sinks).
    pub(crate) fn untyped_input(&mut self, slot: &str) -> PortId {
        self.declare_input(slot, slot, None)
    }

    /// The output `port`: the slot `<producer>.<port>`.
    pub fn output<T: Signal>(&mut self, port: &str) -> Output<T> {
        Output {
            port: self.declare_output(port, Some(SlotType::of::<T>())),
            ty: PhantomData,
        }
    }

    /// The output that makes slot `slot` (any producer's name) of a type its consumers decide
    /// (replay's recorded sources).
    pub(crate) fn untyped_output(&mut self, slot: &str) -> PortId {
        let id = self.decls.next_port();
        self.decls.outputs.push(OutputDecl {
            port: id,
            slot: slot.to_string(),
            ty: None,
            owner: self.owner,
            key: format!("{}.outputs.{slot}", self.key),
        });
        id
    }

    fn declare_output(&mut self, port: &str, ty: Option<SlotType>) -> PortId {
        let id = self.decls.next_port();
        self.decls.outputs.push(OutputDecl {
            port: id,
            slot: format!("{}.{port}", self.producer),
            ty,
            owner: self.owner,
            key: format!("{}.outputs.{port}", self.key),
        });
        id
    }

    /// Refuses inputs the robot file binds but the task does not have (start-up).
    pub(crate) fn finish(self) -> Result<(), GraphError> {
        for port in self.bindings.keys() {
            if !self.used.contains(port) {
                return Err(GraphError {
                    key: format!("{}.inputs.{port}", self.key),
                    reason: "no such input".into(),
                });
            }
        }
        Ok(())
    }
}

/// A task's view of the slots in one step: read inputs, write outputs. Never allocates; every
/// access that cannot be served (a wiring bug the graph check should have caught) is a
/// [`Fault`], never a panic.
#[derive(Clone, Copy)]
pub struct Io<'a> {
    slots: &'a Slots,
}

impl<'a> Io<'a> {
    pub(crate) fn new(slots: &'a Slots) -> Self {
        Self { slots }
    }

    /// Reads input `i`.
    pub fn read<T: Signal>(&self, i: Input<T>) -> Result<Ref<'a, T>, Fault> {
        self.slots.port::<T>(i.port)
    }

    /// Reads slot `k` of list input `list`.
    pub fn read_at<T: Signal>(&self, list: &InputList<T>, k: usize) -> Result<Ref<'a, T>, Fault> {
        let port = *list
            .ports
            .get(k)
            .ok_or(Fault::Task("list index out of range"))?;
        self.slots.port::<T>(port)
    }

    /// True when input `i`'s slot was written in this cycle (a task that runs every n-th cycle
    /// keeps its outputs in between).
    pub fn fresh<T: Signal>(&self, i: Input<T>) -> bool {
        self.slots.port_written(i.port)
    }

    /// Marks the slot behind `port` written in this cycle (a test bench's inputs).
    pub(crate) fn touch(&self, port: PortId) {
        if let Some(s) = self.slots.slot_of(port) {
            self.slots.mark_written(s);
        }
    }

    /// Writes output `o`.
    pub fn write<T: Signal>(&self, o: Output<T>, value: T) -> Result<(), Fault> {
        *self.slots.port_mut::<T>(o.port)? = value;
        Ok(())
    }

    /// Changes output `o` in place (a large output kept between cycles, say).
    pub fn modify<T: Signal>(&self, o: Output<T>) -> Result<RefMut<'a, T>, Fault> {
        self.slots.port_mut::<T>(o.port)
    }

    /// Reads back output `o` as it stands.
    pub fn peek<T: Signal>(&self, o: Output<T>) -> Result<Ref<'a, T>, Fault> {
        self.slots.port::<T>(o.port)
    }
}
