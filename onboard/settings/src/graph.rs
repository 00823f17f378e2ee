//! The task graph of a robot file (`[graph]`): the devices the loop reads at the start of a cycle
//! and writes at its end, the iceoryx2 services it receives and publishes, and its tasks with
//! their kind, rate divisor, budget and inputs, by name.
//!
//! Every value the loop moves lives in a *slot* named after what produces it:
//! `<device>.<port>` (a device's reading), `<task>.<port>` (a task's output), `ipc.<service>`
//! (what arrived over iceoryx2) and `loop.health` (the loop's own state). Naming slots by their
//! producer makes "one producer per slot" true by construction; a task, a device's command or a
//! publisher names the slots it reads. This module checks the shape (names, references, rates,
//! budgets against the period); the runtime checks what only the task kinds know (ports, types,
//! cycles) and names the key the same way (`graph.tasks.<name>.inputs.<port>`).

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::Validator;

/// The producer name of the loop's own slots (`loop.health`).
pub const LOOP_PRODUCER: &str = "loop";

/// The producer name of the slots of received iceoryx2 messages (`ipc.<service>`).
pub const IPC_PRODUCER: &str = "ipc";

/// A robot's task graph.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GraphSpec {
    /// Devices, read at the start of every cycle and written at its end (`[[graph.devices]]`).
    #[serde(default)]
    pub devices: Vec<DeviceSpec>,
    /// iceoryx2 services whose newest message each cycle receives (`[[graph.subscribe]]`).
    #[serde(default)]
    pub subscribe: Vec<SubscribeSpec>,
    /// iceoryx2 services each cycle publishes a slot to (`[[graph.publish]]`).
    #[serde(default)]
    pub publish: Vec<PublishSpec>,
    /// The tasks (`[[graph.tasks]]`). The loop runs them in dependency order; tasks that do not
    /// depend on each other run in the order written here.
    #[serde(default)]
    pub tasks: Vec<TaskSpec>,
}

/// A device of the hardware set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DeviceSpec {
    /// Name: its readings are the slots `<name>.<port>`.
    pub name: String,
    /// Role: `drive_base`, `wifi`, `point_robot`, ...
    pub kind: String,
    /// The slots its writes take, by port (a drive base's `command`).
    #[serde(default)]
    pub inputs: BTreeMap<String, SlotBinding>,
    /// The device's own settings (for example a point robot's `index` in the team).
    #[serde(default)]
    pub config: toml::Table,
}

/// An iceoryx2 service the loop receives.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SubscribeSpec {
    /// The service, by its name in the catalogue (`ipc::catalogue`); the slot is
    /// `ipc.<service>`.
    pub service: String,
}

/// An iceoryx2 service the loop publishes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PublishSpec {
    /// The service, by its name in the catalogue.
    pub service: String,
    /// The slot published (an optional message is published when present).
    pub slot: String,
}

/// A task of the graph.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskSpec {
    /// Name: its outputs are the slots `<name>.<port>`.
    pub name: String,
    /// The task kind (`state_estimator`, `plan_client`, ...).
    pub kind: String,
    /// The task runs every `rate_divisor`-th cycle.
    #[serde(default = "one")]
    pub rate_divisor: u32,
    /// Compute budget per run, µs; a run over it is counted and logged.
    pub budget_us: f64,
    /// The slots its inputs read, by port.
    #[serde(default)]
    pub inputs: BTreeMap<String, SlotBinding>,
    /// The task's own settings, read by its kind.
    #[serde(default)]
    pub config: toml::Table,
}

fn one() -> u32 {
    1
}

/// The slot (or, for a list port, the slots) an input reads: `"producer.port"` or a list of them.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
#[serde(untagged)]
pub enum SlotBinding {
    /// One slot.
    One(String),
    /// Several slots of the same type, in order (one per robot of a team, say).
    Many(Vec<String>),
}

impl<'de> Deserialize<'de> for SlotBinding {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        // By hand rather than derived `untagged`, whose error ("did not match any variant")
        // would not say what was expected.
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = SlotBinding;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("a slot name \"producer.port\" or a list of them")
            }
            fn visit_str<E: serde::de::Error>(self, s: &str) -> Result<SlotBinding, E> {
                Ok(SlotBinding::One(s.to_string()))
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(
                self,
                mut seq: A,
            ) -> Result<SlotBinding, A::Error> {
                let mut v = Vec::new();
                while let Some(s) = seq.next_element::<String>()? {
                    v.push(s);
                }
                Ok(SlotBinding::Many(v))
            }
        }
        d.deserialize_any(V)
    }
}

impl SlotBinding {
    /// The slot names, in order.
    pub fn names(&self) -> &[String] {
        match self {
            Self::One(s) => std::slice::from_ref(s),
            Self::Many(v) => v,
        }
    }
}

/// A name usable as a producer or port: ASCII letters, digits and `_`, not empty.
pub fn valid_name(s: &str) -> bool {
    !s.is_empty() && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// Splits a slot name `producer.port`; `None` when it is not of that form.
pub fn split_slot(slot: &str) -> Option<(&str, &str)> {
    let (producer, port) = slot.split_once('.')?;
    (valid_name(producer) && valid_name(port)).then_some((producer, port))
}

impl GraphSpec {
    /// The key of task `name` in errors.
    pub fn task_key(name: &str) -> String {
        format!("graph.tasks.{name}")
    }

    /// The key of device `name` in errors.
    pub fn device_key(name: &str) -> String {
        format!("graph.devices.{name}")
    }

    /// Checks names, references, rates and budgets; `period_us` is the control period.
    pub(crate) fn validate(&self, period_us: f64, v: &mut Validator) {
        let mut producers: Vec<&str> = vec![LOOP_PRODUCER, IPC_PRODUCER];
        for (i, d) in self.devices.iter().enumerate() {
            let key = Self::device_key(&d.name);
            if !valid_name(&d.name) {
                v.check(
                    format!("graph.devices[{i}].name"),
                    Err(format!(
                        "must be ASCII letters, digits or '_', got {:?}",
                        d.name
                    )),
                );
            }
            if producers.contains(&d.name.as_str()) {
                v.check(
                    format!("{key}.name"),
                    Err("names another device, a task or a reserved producer (loop, ipc)".into()),
                );
            }
            producers.push(&d.name);
        }
        for (i, t) in self.tasks.iter().enumerate() {
            let key = Self::task_key(&t.name);
            if !valid_name(&t.name) {
                v.check(
                    format!("graph.tasks[{i}].name"),
                    Err(format!(
                        "must be ASCII letters, digits or '_', got {:?}",
                        t.name
                    )),
                );
            }
            if producers.contains(&t.name.as_str()) {
                v.check(
                    format!("{key}.name"),
                    Err("names another task, a device or a reserved producer (loop, ipc)".into()),
                );
            }
            producers.push(&t.name);
            if t.rate_divisor == 0 {
                v.check(
                    format!("{key}.rate_divisor"),
                    Err("must be at least 1".into()),
                );
            }
            if !(t.budget_us.is_finite() && t.budget_us >= 0.0) {
                v.check(
                    format!("{key}.budget_us"),
                    Err(format!("must be a finite number >= 0, got {}", t.budget_us)),
                );
            }
        }
        let slot_ok = |s: &str| split_slot(s).is_some_and(|(p, _)| producers.contains(&p));
        let check_binding = |key: String, b: &SlotBinding, v: &mut Validator| {
            if b.names().is_empty() {
                v.check(key.clone(), Err("names no slot".into()));
            }
            for s in b.names() {
                if !slot_ok(s) {
                    v.check(
                        key.clone(),
                        Err(format!(
                            "{s:?} is not a slot: slots are `<producer>.<port>` where the \
                             producer is a device, a task, `ipc` or `loop`"
                        )),
                    );
                }
            }
        };
        for d in &self.devices {
            for (port, b) in &d.inputs {
                check_binding(format!("{}.inputs.{port}", Self::device_key(&d.name)), b, v);
            }
        }
        for t in &self.tasks {
            for (port, b) in &t.inputs {
                check_binding(format!("{}.inputs.{port}", Self::task_key(&t.name)), b, v);
            }
        }
        for (i, p) in self.publish.iter().enumerate() {
            check_binding(
                format!("graph.publish[{i}].slot"),
                &SlotBinding::One(p.slot.clone()),
                v,
            );
        }
        let mut seen = Vec::new();
        for (i, s) in self.subscribe.iter().enumerate() {
            if seen.contains(&s.service.as_str()) {
                v.check(
                    format!("graph.subscribe[{i}].service"),
                    Err(format!("{:?} is subscribed twice", s.service)),
                );
            }
            seen.push(&s.service);
        }
        // Every task may run in the same cycle (cycle 0 runs them all), so their budgets must
        // fit one period together.
        let mut total = 0.0;
        for t in &self.tasks {
            total += t.budget_us.max(0.0);
            if total > period_us {
                v.check(
                    format!("{}.budget_us", Self::task_key(&t.name)),
                    Err(format!(
                        "the budgets up to this task add up to {total} µs, over the {period_us} µs control period"
                    )),
                );
                break;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn graph(text: &str) -> GraphSpec {
        toml::from_str(text).expect("parses")
    }

    fn first_error(g: &GraphSpec, period_us: f64) -> Option<(String, String)> {
        let mut v = Validator::new();
        g.validate(period_us, &mut v);
        v.finish().err()
    }

    const GOOD: &str = r#"
        [[devices]]
        name = "base"
        kind = "drive_base"
        inputs = { command = "follow.command" }

        [[tasks]]
        name = "follow"
        kind = "path_follower"
        budget_us = 50
        inputs = { odometry = "base.odometry", plan = "ipc.plan" }

        [[subscribe]]
        service = "plan"

        [[publish]]
        service = "robot_state"
        slot = "follow.state"
    "#;

    #[test]
    fn a_well_formed_graph_passes() {
        assert_eq!(first_error(&graph(GOOD), 10_000.0), None);
    }

    #[test]
    fn a_reference_to_an_unknown_producer_names_the_key() {
        let g = graph(&GOOD.replace("base.odometry", "bse.odometry"));
        let (key, reason) = first_error(&g, 10_000.0).expect("error");
        assert_eq!(key, "graph.tasks.follow.inputs.odometry");
        assert!(reason.contains("\"bse.odometry\""), "{reason}");
    }

    #[test]
    fn budgets_over_the_period_are_refused() {
        let (key, reason) = first_error(&graph(GOOD), 40.0).expect("error");
        assert_eq!(key, "graph.tasks.follow.budget_us");
        assert!(reason.contains("40 µs"), "{reason}");
    }

    #[test]
    fn duplicate_names_and_bad_divisors_are_refused() {
        let g = graph(&GOOD.replace("name = \"follow\"", "name = \"base\""));
        assert_eq!(
            first_error(&g, 10_000.0).map(|e| e.0),
            Some("graph.tasks.base.name".to_string())
        );
        let g = graph(&GOOD.replace("budget_us = 50", "budget_us = 50\nrate_divisor = 0"));
        assert_eq!(
            first_error(&g, 10_000.0).map(|e| e.0),
            Some("graph.tasks.follow.rate_divisor".to_string())
        );
    }

    #[test]
    fn list_inputs_parse_and_are_checked() {
        let g = graph(&GOOD.replace(
            "plan = \"ipc.plan\"",
            "plan = \"ipc.plan\", all = [\"base.odometry\", \"nope\"]",
        ));
        assert_eq!(g.tasks[0].inputs["all"].names().len(), 2);
        let (key, _) = first_error(&g, 10_000.0).expect("error");
        assert_eq!(key, "graph.tasks.follow.inputs.all");
    }
}
