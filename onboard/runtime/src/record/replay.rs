//! Replay: a record's sources fed back through the same tasks, every sink compared bit for bit.
//!
//! Each section rebuilds its graph from the recorded description (task kinds, bindings and
//! resolved configurations), with the record in place of every device, service and the loop's
//! own slots. A slot's type comes from the tasks that read or write it and must match the
//! recorded type name: a record of another build is refused rather than misread.

use std::any::Any;
use std::collections::BTreeMap;

use hal::Nanos;
use serde::Serialize;

use super::format::{FrameView, SectionHeader};
use super::reader::{Block, RecordReadError, RecordReader};
use crate::control_loop::{CycleTime, Running, run_tasks};
use crate::endpoint::Endpoint;
use crate::events::EventBuffer;
use crate::graph::{Graph, GraphBuilder};
use crate::ports::{Io, PortBinder};
use crate::stats::{LoopStats, Stopwatch};
use crate::task::{Context, TaskSet};

/// What one section's replay found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SectionReplay {
    /// The run or phase.
    pub run: String,
    /// Cycles replayed.
    pub cycles: u64,
    /// Every sink was bit-identical in every cycle.
    pub identical: bool,
    /// The first cycle (from the section's start) whose sinks differ.
    pub first_differing_cycle: Option<u64>,
    /// The first slot that differed there.
    pub first_differing_slot: Option<String>,
    /// Cycles whose sinks differ.
    pub differing_cycles: u64,
}

/// The outcome of a replay.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReplayReport {
    /// The mission.
    pub mission: String,
    /// Cycles replayed, all sections.
    pub cycles: u64,
    /// Every sink of every section was bit-identical.
    pub identical: bool,
    /// Per section.
    pub sections: Vec<SectionReplay>,
    /// Why the record ends early, when it was cut short (the frames before were replayed).
    pub truncated: Option<String>,
}

/// Replay needs no timing: a stopwatch that stands still.
struct StillWatch;

impl Stopwatch for StillWatch {
    fn now_ns(&self) -> u64 {
        0
    }
}

/// Stands for the record at the edge of a replayed graph: its ports only (the replay feeds and
/// compares the slots itself).
struct RecordEdge(&'static str);

impl Endpoint for RecordEdge {
    fn name(&self) -> &str {
        self.0
    }
    fn read(&mut self, _: &mut Context<'_>, _: &Io<'_>) {}
    fn write(&mut self, _: &mut Context<'_>, _: &Io<'_>) {}
    fn safe_state(&mut self, _: Nanos) {}
    fn as_any_mut(&mut self) -> &mut dyn Any {
        self
    }
}

struct Section<T> {
    graph: Graph<T>,
    tasks: Vec<Running<T>>,
    /// For each recorded source and sink, in record order: the replay slot, or `None` when no
    /// task reads or writes it (a pass-through is identical by construction).
    sources: Vec<Option<usize>>,
    sinks: Vec<(String, Option<usize>)>,
    report: SectionReplay,
}

fn build_section<T: TaskSet>(
    h: &SectionHeader,
    corrupt: impl Fn(String) -> RecordReadError,
) -> Result<Section<T>, RecordReadError> {
    let d = &h.graph;
    let mut b = GraphBuilder::<T>::bare(d.period_ns);
    let empty = BTreeMap::new();
    let as_err = |e: crate::graph::GraphError| corrupt(format!("section {:?}: {e}", h.run));
    b.add_endpoint(
        "record",
        "record".into(),
        &empty,
        |p: &mut PortBinder<'_>| {
            for s in &d.sources {
                p.untyped_output(&s.slot);
            }
            Ok(Box::new(RecordEdge("record")))
        },
    )
    .map_err(as_err)?;
    for t in &d.tasks {
        b.add_recorded_task(t).map_err(as_err)?;
    }
    b.add_endpoint(
        "compare",
        "compare".into(),
        &empty,
        |p: &mut PortBinder<'_>| {
            for s in &d.sinks {
                p.untyped_input(&s.slot);
            }
            Ok(Box::new(RecordEdge("compare")))
        },
    )
    .map_err(as_err)?;
    let mut graph = b.finish().map_err(as_err)?;
    let lookup = |slot: &str, ty: &str| -> Result<Option<usize>, RecordReadError> {
        match graph.slots.find(slot) {
            None => Ok(None),
            Some(i) if graph.slots.infos()[i].ty.name == ty => Ok(Some(i)),
            Some(i) => Err(corrupt(format!(
                "slot {slot:?} was recorded as {ty}, this build reads {}: a record of another build",
                graph.slots.infos()[i].ty.name
            ))),
        }
    };
    let sources = d
        .sources
        .iter()
        .map(|s| lookup(&s.slot, &s.ty))
        .collect::<Result<Vec<_>, _>>()?;
    let sinks = d
        .sinks
        .iter()
        .map(|s| lookup(&s.slot, &s.ty).map(|i| (s.slot.clone(), i)))
        .collect::<Result<Vec<_>, _>>()?;
    let tasks = std::mem::take(&mut graph.tasks)
        .into_iter()
        .map(|s| Running {
            s,
            activated: false,
        })
        .collect();
    Ok(Section {
        graph,
        tasks,
        sources,
        sinks,
        report: SectionReplay {
            run: h.run.clone(),
            cycles: 0,
            identical: true,
            first_differing_cycle: None,
            first_differing_slot: None,
            differing_cycles: 0,
        },
    })
}

/// Replays every section of `reader` through tasks of the set `T`.
pub fn replay<T: TaskSet>(reader: &mut RecordReader) -> Result<ReplayReport, RecordReadError> {
    let mut report = ReplayReport {
        mission: String::new(),
        cycles: 0,
        identical: true,
        sections: Vec::new(),
        truncated: None,
    };
    let mut current: Option<Section<T>> = None;
    let mut events = EventBuffer::default();
    let mut stats = LoopStats::default();
    let mut buf = vec![0u8; super::format::MAX_FRAME];
    loop {
        let block = match reader.next_block()? {
            Some(Block::Section(h)) => {
                if let Some(s) = current.take() {
                    report.sections.push(s.report);
                }
                report.mission = h.mission.clone();
                let s = build_section::<T>(&h, |r| reader.corrupt_last(r))?;
                stats = LoopStats::new(s.tasks.len());
                current = Some(s);
                continue;
            }
            Some(Block::Frame(f)) => f.to_vec(),
            None => break,
        };
        let Some(s) = current.as_mut() else {
            return Err(reader.corrupt_last("a frame before any section header".into()));
        };
        let mut frame = FrameView::parse(&block)
            .ok_or_else(|| reader.corrupt_last("frame shorter than its cycle and time".into()))?;
        let slots = &s.graph.slots;
        slots.begin_cycle(frame.cycle);
        for src in &s.sources {
            let v = frame
                .next_value()
                .map_err(|e| reader.corrupt_last(e.into()))?
                .ok_or_else(|| reader.corrupt_last("frame ends before its sources".into()))?;
            if let Some(slot) = src {
                slots.decode(*slot, v.bytes).map_err(|e| {
                    reader.corrupt_last(format!(
                        "source {:?} does not decode ({e:?})",
                        slots.infos()[*slot].name
                    ))
                })?;
            }
        }
        let io = Io::new(slots);
        run_tasks(
            &mut s.tasks,
            &io,
            CycleTime {
                now_ns: frame.now_ns,
                cycle: frame.cycle,
                period_ns: s.graph.meta.description.period_ns,
            },
            &mut events,
            &mut stats,
            &StillWatch,
        );
        events.clear();
        let mut differs: Option<&str> = None;
        for (name, slot) in &s.sinks {
            let v = frame
                .next_value()
                .map_err(|e| reader.corrupt_last(e.into()))?
                .ok_or_else(|| reader.corrupt_last("frame ends before its sinks".into()))?;
            let Some(slot) = slot else { continue };
            let same = slots.written_this_cycle(*slot) == v.written
                && slots
                    .encode(*slot, &mut buf)
                    .is_ok_and(|n| &buf[..n] == v.bytes);
            if !same && differs.is_none() {
                differs = Some(name);
            }
        }
        if !frame.at_end() {
            return Err(reader.corrupt_last("frame holds more values than its section".into()));
        }
        if let Some(name) = differs {
            s.report.identical = false;
            s.report.differing_cycles += 1;
            if s.report.first_differing_cycle.is_none() {
                s.report.first_differing_cycle = Some(s.report.cycles);
                s.report.first_differing_slot = Some(name.to_string());
            }
        }
        s.report.cycles += 1;
    }
    if let Some(s) = current.take() {
        report.sections.push(s.report);
    }
    report.cycles = report.sections.iter().map(|s| s.cycles).sum();
    report.identical = report.sections.iter().all(|s| s.identical);
    report.truncated = reader.truncated().map(str::to_string);
    Ok(report)
}
