//! The runtime with toy tasks and a toy device: graph checks name the key, tasks run in
//! dependency order, a fault writes the safe output, cycles never allocate, and a record replays
//! bit for bit while corruption is found and named.

use std::any::Any;
use std::collections::BTreeMap;

use hal::{Clock, Nanos};
use runtime::alloc_count::{CountingAllocator, thread_allocations};
use runtime::graph::GraphBuilder;
use runtime::record::{RecordReader, RecordSink, SectionHeader, replay};
use runtime::{
    BuildContext, ConfigIssue, Context, ControlLoop, Endpoint, Fault, GraphError, Input, InputList,
    Io, LoopHealth, Output, PortBinder, Task,
};
use serde::{Deserialize, Serialize};
use settings::graph::{GraphSpec, SlotBinding};

#[global_allocator]
static ALLOCATOR: CountingAllocator<std::alloc::System> = CountingAllocator(std::alloc::System);

/// y = gain * x.
struct Scale {
    x: Input<f64>,
    y: Output<f64>,
    gain: f64,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ScaleConfig {
    gain: f64,
}

impl Task for Scale {
    const KIND: &'static str = "scale";
    type Config = ScaleConfig;

    fn configure(section: &toml::Table, _: &BuildContext<'_>) -> Result<ScaleConfig, ConfigIssue> {
        let c: ScaleConfig = runtime::task::read_section(section)?;
        if !c.gain.is_finite() {
            return Err(ConfigIssue::new("gain", "must be finite"));
        }
        Ok(c)
    }

    fn new(c: &ScaleConfig, p: &mut PortBinder<'_>) -> Result<Self, GraphError> {
        Ok(Self {
            x: p.input("x")?,
            y: p.output("y"),
            gain: c.gain,
        })
    }

    fn process(&mut self, _: &mut Context<'_>, io: &Io<'_>) -> Result<(), Fault> {
        let x = *io.read(self.x)?;
        io.write(self.y, self.gain * x)
    }

    fn safe_output(&mut self, _: &mut Context<'_>, io: &Io<'_>) {
        let _ = io.write(self.y, 0.0);
    }
}

/// sum = Σ xs; faults above `limit` (safe output: -1), and reports the loop's fault bits.
struct Sum {
    xs: InputList<f64>,
    health: Input<LoopHealth>,
    sum: Output<Option<f64>>,
    seen_faults: Output<u64>,
    limit: f64,
}

#[derive(Serialize, Deserialize)]
struct SumConfig {
    limit: f64,
}

impl Task for Sum {
    const KIND: &'static str = "sum";
    type Config = SumConfig;

    fn configure(section: &toml::Table, _: &BuildContext<'_>) -> Result<SumConfig, ConfigIssue> {
        runtime::task::read_section(section)
    }

    fn new(c: &SumConfig, p: &mut PortBinder<'_>) -> Result<Self, GraphError> {
        Ok(Self {
            xs: p.input_list("xs")?,
            health: p.input("health")?,
            sum: p.output("sum"),
            seen_faults: p.output("seen_faults"),
            limit: c.limit,
        })
    }

    fn process(&mut self, _: &mut Context<'_>, io: &Io<'_>) -> Result<(), Fault> {
        io.write(self.seen_faults, io.read(self.health)?.faulted_tasks)?;
        let mut s = 0.0;
        for k in 0..self.xs.len() {
            s += *io.read_at(&self.xs, k)?;
        }
        if s > self.limit {
            return Err(Fault::Task("sum over its limit"));
        }
        io.write(self.sum, Some(s))
    }

    fn safe_output(&mut self, _: &mut Context<'_>, io: &Io<'_>) {
        let _ = io.write(self.sum, Some(-1.0));
    }
}

runtime::task_set! {
    /// The toy kinds.
    enum Toy {
        Scale(Scale),
        Sum(Sum),
    }
}

/// A device: `ramp.value` counts up each cycle; it keeps every command it is given.
struct Ramp {
    value: Output<f64>,
    command: Input<Option<f64>>,
    next: f64,
    commands: Vec<Option<f64>>,
}

impl Endpoint for Ramp {
    fn name(&self) -> &str {
        "ramp"
    }
    fn read(&mut self, _: &mut Context<'_>, io: &Io<'_>) {
        let _ = io.write(self.value, self.next);
        self.next += 1.0;
    }
    fn write(&mut self, _: &mut Context<'_>, io: &Io<'_>) {
        // Within capacity: no allocation.
        if self.commands.len() < self.commands.capacity() {
            self.commands
                .push(io.read(self.command).map_or(None, |c| *c));
        }
    }
    fn safe_state(&mut self, _: Nanos) {}
    fn as_any_mut(&mut self) -> &mut dyn Any {
        self
    }
}

struct StepClock(Nanos);

impl Clock for StepClock {
    fn now(&self) -> Nanos {
        self.0
    }
    fn sleep_until(&mut self, d: Nanos) {
        self.0 = self.0.max(d);
    }
}

const GRAPH: &str = r#"
    [[tasks]]
    name = "total"
    kind = "sum"
    budget_us = 10
    inputs = { xs = ["double.y", "triple.y", "ramp.value"], health = "loop.health" }
    config = { limit = 40.0 }

    [[tasks]]
    name = "double"
    kind = "scale"
    budget_us = 10
    inputs = { x = "ramp.value" }
    config = { gain = 2.0 }

    [[tasks]]
    name = "triple"
    kind = "scale"
    budget_us = 10
    inputs = { x = "double.y" }
    config = { gain = 1.5 }
"#;

fn robot() -> settings::RobotConfig {
    let text = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/robots/ugv.toml"),
    )
    .expect("robot file");
    settings::parse_toml(std::path::Path::new("ugv.toml"), &text).expect("robot parses")
}

fn build(text: &str) -> Result<runtime::Graph<Toy>, GraphError> {
    let spec: GraphSpec = toml::from_str(text).expect("graph parses");
    let robot = robot();
    let ctx = BuildContext {
        robot: &robot,
        mission: None,
        goals: &[],
        period_ns: 10_000_000,
    };
    let mut b = GraphBuilder::<Toy>::new(10_000_000);
    let inputs = BTreeMap::from([("command".to_string(), SlotBinding::One("total.sum".into()))]);
    b.add_endpoint("ramp", "graph.devices.ramp".into(), &inputs, |p| {
        Ok(Box::new(Ramp {
            value: p.output("value"),
            command: p.input("command")?,
            next: 1.0,
            commands: Vec::with_capacity(1000),
        }))
    })?;
    for t in &spec.tasks {
        b.add_task(t, &ctx)?;
    }
    b.finish()
}

fn error_of(text: &str) -> GraphError {
    build(text).err().expect("refused")
}

#[test]
fn tasks_run_in_dependency_order() {
    let g = build(GRAPH).expect("builds");
    assert_eq!(g.task_names(), ["double", "triple", "total"]);
    let d = g.description();
    let sources: Vec<&str> = d.sources.iter().map(|s| s.slot.as_str()).collect();
    assert_eq!(sources, ["loop.health", "ramp.value"]);
    assert_eq!(d.sinks[0].slot, "total.sum");
}

#[test]
fn graph_errors_name_the_key() {
    let e = error_of(&GRAPH.replace("\"triple.y\", ", "\"quad.y\", "));
    assert_eq!(e.key, "graph.tasks.total.inputs.xs");
    assert!(
        e.reason.contains("no producer") && e.reason.contains("quad.y"),
        "{e}"
    );

    let e = error_of(&GRAPH.replace("health = \"loop.health\"", "health = \"ramp.value\""));
    assert_eq!(e.key, "graph.tasks.total.inputs.health");
    assert!(e.reason.contains("type mismatch"), "{e}");

    let e = error_of(&GRAPH.replace("x = \"ramp.value\"", "x = \"triple.y\""));
    assert!(e.reason.contains("circle"), "{e}");
    assert!(e.key.starts_with("graph.tasks."), "{e}");

    let e = error_of(&GRAPH.replace("kind = \"scale\"", "kind = \"scal\""));
    assert_eq!(e.key, "graph.tasks.double.kind");
    assert!(e.reason.contains("kinds: scale, sum"), "{e}");

    let e = error_of(&GRAPH.replace(
        "inputs = { x = \"ramp.value\" }",
        "inputs = { x = \"ramp.value\", z = \"ramp.value\" }",
    ));
    assert_eq!(e.key, "graph.tasks.double.inputs.z");

    let e = error_of(&GRAPH.replace("inputs = { x = \"double.y\" }", "inputs = {}"));
    assert_eq!(e.key, "graph.tasks.triple.inputs.x");

    let e = error_of(&GRAPH.replace("gain = 2.0", "gain = \"two\""));
    assert_eq!(e.key, "graph.tasks.double.config.gain");

    let e = error_of(&GRAPH.replace("x = \"double.y\"", "x = \"triple.y\""));
    assert!(e.reason.contains("its own output"), "{e}");
}

fn ramp_commands(lp: &mut ControlLoop<StepClock, Toy>) -> Vec<Option<f64>> {
    lp.endpoint::<Ramp>("ramp").expect("ramp").commands.clone()
}

#[test]
fn a_fault_writes_the_safe_output_and_the_loop_reports_it_next_cycle() {
    let mut lp =
        ControlLoop::new(StepClock(0), build(GRAPH).expect("builds"), false).expect("starts");
    lp.activate().expect("activates");
    let faults = lp.slot::<u64>("total.seen_faults").expect("slot");
    let mut seen = Vec::new();
    for _ in 0..8 {
        lp.cycle();
        seen.push(*lp.read(faults).expect("reads"));
        lp.sleep();
    }
    // ramp = 1, 2, ...: sum = x + 2x + 3x = 6x, over 40 from x = 7 on.
    let c = ramp_commands(&mut lp);
    assert_eq!(c[..6], [6.0, 12.0, 18.0, 24.0, 30.0, 36.0].map(Some));
    assert_eq!(c[6], Some(-1.0));
    assert_eq!(seen[6], 0, "the cycle of the fault does not see it yet");
    assert_eq!(
        seen[7],
        1 << 2,
        "the next cycle sees task 2 (total) faulted"
    );
    assert!(
        lp.events()
            .as_slice()
            .iter()
            .any(|e| matches!(e.kind, runtime::EventKind::TaskFault { .. }))
    );
}

#[test]
fn cycles_after_start_up_never_allocate() {
    let mut lp =
        ControlLoop::new(StepClock(0), build(GRAPH).expect("builds"), false).expect("starts");
    lp.activate().expect("activates");
    lp.cycle();
    let before = thread_allocations();
    for _ in 0..500 {
        lp.cycle();
        lp.sleep();
    }
    assert_eq!(thread_allocations() - before, 0);
    assert_eq!(lp.stats().alloc_per_cycle_max, 0);
    // The counter counts: this allocates once.
    let v = Box::new(3u8);
    assert!(thread_allocations() > before && *v == 3);
}

fn section(run: &str) -> SectionHeader {
    SectionHeader {
        mission: "toy".into(),
        run: run.into(),
        seed: 1,
        robot: "ugv1".into(),
        graph: runtime::graph::GraphDescription {
            period_ns: 0,
            tasks: Vec::new(),
            sources: Vec::new(),
            sinks: Vec::new(),
        },
    }
}

fn record(path: &std::path::Path, runs: usize, cycles: usize) {
    let mut sink = Some(RecordSink::create(path).expect("creates"));
    for r in 0..runs {
        let mut lp =
            ControlLoop::new(StepClock(0), build(GRAPH).expect("builds"), false).expect("starts");
        lp.record_into(sink.take().expect("sink"), section(&format!("run{r}")))
            .expect("section");
        for _ in 0..cycles {
            lp.wait_for_record_room();
            lp.cycle();
            lp.sleep();
        }
        sink = lp.shut_down();
    }
    let s = sink.expect("sink").finish().expect("written");
    assert_eq!(
        (s.frames, s.dropped, s.sections),
        ((runs * cycles) as u64, 0, runs as u64)
    );
}

fn replay_bytes(
    bytes: Vec<u8>,
) -> Result<runtime::record::ReplayReport, runtime::record::RecordReadError> {
    let mut r = RecordReader::from_bytes(std::path::Path::new("rec.bin"), bytes)?;
    replay::<Toy>(&mut r)
}

#[test]
fn records_replay_bit_for_bit_and_corruption_is_found() {
    let dir = std::env::temp_dir().join(format!("runtime-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let path = dir.join("toy.rec");
    record(&path, 2, 20);
    let bytes = std::fs::read(&path).expect("read");

    let rep = replay_bytes(bytes.clone()).expect("replays");
    assert!(rep.identical, "{rep:?}");
    assert_eq!(rep.cycles, 40);
    assert_eq!(rep.sections.len(), 2);
    assert_eq!(rep.sections[1].run, "run1");
    assert!(rep.truncated.is_none());

    // A flipped bit anywhere inside a block: the checksum names the block and its offset.
    let mut flipped = bytes.clone();
    let at = bytes.len() / 2;
    flipped[at] ^= 0x10;
    let e = replay_bytes(flipped).expect_err("corrupt").to_string();
    assert!(
        e.contains("block") && e.contains("byte") && e.contains("checksum"),
        "{e}"
    );

    // A cut-off tail is an interrupted recording: a warning, the frames before it replayed.
    let rep = replay_bytes(bytes[..bytes.len() - 5].to_vec()).expect("replays");
    assert!(
        rep.truncated.is_some() && rep.identical && rep.cycles == 39,
        "{rep:?}"
    );

    // A bad length in the middle is corruption, not a short record: the header's own checksum
    // finds it before the length is believed.
    let mut bad_len = bytes.clone();
    let head = runtime::record::format::BLOCK_HEADER_LEN;
    let second_block = 8 + head + u32::from_le_bytes(bytes[9..13].try_into().expect("4")) as usize;
    bad_len[second_block + 1..second_block + 5].copy_from_slice(&u32::MAX.to_le_bytes());
    let e = replay_bytes(bad_len).expect_err("corrupt").to_string();
    assert!(
        e.contains("block 1") && e.contains("header checksum"),
        "{e}"
    );

    // A changed sink value with a valid checksum (a different build, say) is a difference, found
    // at its cycle and slot.
    let rep = {
        let mut r = RecordReader::from_bytes(std::path::Path::new("r"), bytes.clone()).expect("ok");
        let mut out = bytes[..8].to_vec();
        let mut n = 0;
        while let Some(b) = r.next_block().expect("reads") {
            match b {
                runtime::record::reader::Block::Section(h) => {
                    let json = serde_json::to_vec(&h).expect("json");
                    out.extend_from_slice(&runtime::record::format::block_header(1, &json));
                    out.extend_from_slice(&json);
                }
                runtime::record::reader::Block::Frame(f) => {
                    let mut f = f.to_vec();
                    if n == 5 {
                        let last = f.len() - 1;
                        f[last] ^= 0x01; // inside the last sink value
                    }
                    n += 1;
                    out.extend_from_slice(&runtime::record::format::block_header(2, &f));
                    out.extend_from_slice(&f);
                }
            }
        }
        replay_bytes(out).expect("replays")
    };
    assert!(!rep.identical);
    assert_eq!(rep.sections[0].first_differing_cycle, Some(5));
    assert_eq!(
        rep.sections[0].first_differing_slot.as_deref(),
        Some("total.sum")
    );
    assert_eq!(rep.sections[0].differing_cycles, 1);

    let e = replay_bytes(b"NOTREC00".to_vec())
        .expect_err("not a record")
        .to_string();
    assert!(e.contains("not an onboard record"), "{e}");

    // Garbage behind valid checksums (a record of a buggy build, say) is refused or replayed,
    // never a panic.
    let mut state = 0x2545_f491_4f6c_dd1d_u64;
    let mut next = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    for _ in 0..3_000 {
        let mut m = bytes.clone();
        for _ in 0..(next() % 6 + 1) {
            let at = 8 + (next() as usize) % (m.len() - 8);
            m[at] = next() as u8;
        }
        runtime::record::format::reseal(&mut m);
        let _ = replay_bytes(m);
    }
}

#[test]
fn a_loop_started_at_a_deadline_cycles_on_that_grid() {
    let mut lp =
        ControlLoop::new(StepClock(3_217), build(GRAPH).expect("builds"), false).expect("starts");
    lp.activate().expect("activates");
    let period = 10_000_000;
    assert!(lp.start_at(2 * period));
    lp.sleep();
    for k in 2..6 {
        assert_eq!(lp.clock().0, k * period, "cycle {k} wakes on the grid");
        lp.cycle();
        lp.sleep();
    }
    assert!(!lp.start_at(0), "too late once the loop runs");
    assert_eq!(lp.deadline(), 6 * period);
}
