//! The robot's side of a tactile planner: the same messages to the planner's state in this
//! process, or over iceoryx2 to the planner process (`onboard explore-planner`,
//! `onboard deform-planner`), whose answers are waited for.

use std::time::{Duration, Instant};

use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use ipc::{IpcNode, PointCloudMsg, RegionQueryMsg, TactilePlan, TouchReportMsg, Transport};
use planners::deform_service::DeformState;
use planners::explore_service::ExploreState;

use crate::children::ChildProcess;
use crate::error::MissionError;
use crate::kinds::ugv::MissionFiles;

/// Wall time one answer may take. Our choice: a step computes in about a second; this covers a
/// loaded machine many times over.
const REPLY_TIMEOUT: Duration = Duration::from_secs(120);

/// The planner process and this side's endpoints.
pub struct ProcessLink {
    planner: ChildProcess,
    _node: IpcNode,
    clouds: Publisher<Transport, PointCloudMsg, ()>,
    touches: Publisher<Transport, TouchReportMsg, ()>,
    queries: Option<Publisher<Transport, RegionQueryMsg, ()>>,
    plans: Subscriber<Transport, TactilePlan, ()>,
}

/// Which planner.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlannerKind {
    /// The exploration planner (annex D).
    Explore,
    /// The β-field planner (annex E).
    Deform,
}

impl ProcessLink {
    /// Starts the planner for `files`' mission (`extra` arguments after its mission and
    /// namespace) and waits for its first answer.
    pub fn start(
        files: &MissionFiles,
        kind: PlannerKind,
        extra: &[String],
    ) -> Result<Self, MissionError> {
        use ipc::catalogue as c;
        let setup = files.ipc(crate::paths::run_namespace());
        let node = ipc::open_node(
            &format!("tactile-client-{}", std::process::id()),
            setup.config.as_deref(),
        )?;
        let (ns, robot) = (&setup.namespace, &setup.robot);
        let (role, clouds, touches, queries, plans, ping, pong) = match kind {
            PlannerKind::Explore => (
                "explore-planner",
                c::EXPLORE_CLOUD.publisher(&node, ns, robot)?,
                c::EXPLORE_TOUCH.publisher(&node, ns, robot)?,
                Some(c::EXPLORE_QUERY.publisher(&node, ns, robot)?),
                c::EXPLORE_PLAN.subscriber(&node, ns, robot)?,
                &c::EXPLORE_PING,
                &c::EXPLORE_PONG,
            ),
            PlannerKind::Deform => (
                "deform-planner",
                c::DEFORM_CLOUD.publisher(&node, ns, robot)?,
                c::DEFORM_TOUCH.publisher(&node, ns, robot)?,
                None,
                c::DEFORM_PLAN.subscriber(&node, ns, robot)?,
                &c::DEFORM_PING,
                &c::DEFORM_PONG,
            ),
        };
        let planner =
            crate::children::start_planner(role, &files.mission_path, &setup, extra, ping, pong)?;
        Ok(Self {
            planner,
            _node: node,
            clouds,
            touches,
            queries,
            plans,
        })
    }

    fn wait(&mut self, seq: u64) -> Result<TactilePlan, MissionError> {
        let start = Instant::now();
        loop {
            if let Some(e) = self.planner.failure() {
                return Err(e);
            }
            while let Ok(Some(sample)) = self.plans.receive() {
                let p: TactilePlan = *sample;
                if p.request_seq == seq {
                    return Ok(p);
                }
            }
            if start.elapsed() > REPLY_TIMEOUT {
                return Err(MissionError::Runtime(format!(
                    "the tactile planner did not answer message {seq} within {REPLY_TIMEOUT:?}"
                )));
            }
            std::thread::sleep(Duration::from_micros(200));
        }
    }
}

/// Sends `m` (message number `seq`) on `port`.
fn send<T: ipc::Message>(
    port: &Publisher<Transport, T, ()>,
    m: &T,
    what: &str,
    seq: u64,
) -> Result<(), MissionError> {
    port.send_copy(*m)
        .map(|_| ())
        .map_err(|e| MissionError::Runtime(format!("{what} {seq} not sent to the planner: {e:?}")))
}

/// Where the exploration planner runs.
pub enum ExploreLink {
    /// In this process.
    Local(Box<ExploreState>),
    /// Its own process.
    Process(Box<ProcessLink>),
}

impl ExploreLink {
    /// Sends a surface cloud; the answer holds the step's targets.
    pub fn cloud(&mut self, m: &PointCloudMsg) -> Result<TactilePlan, MissionError> {
        match self {
            Self::Local(s) => Ok(s.cloud(m)),
            Self::Process(p) => {
                send(&p.clouds, m, "cloud", m.seq)?;
                p.wait(m.seq)
            }
        }
    }

    /// Sends a touch's measurements; the answer acknowledges them.
    pub fn touch(&mut self, m: &TouchReportMsg) -> Result<TactilePlan, MissionError> {
        match self {
            Self::Local(s) => Ok(s.touch(m)),
            Self::Process(p) => {
                send(&p.touches, m, "touch", m.seq)?;
                p.wait(m.seq)
            }
        }
    }

    /// Asks for the regions' labels.
    pub fn query(&mut self, m: &RegionQueryMsg) -> Result<TactilePlan, MissionError> {
        match self {
            Self::Local(s) => Ok(s.query(m)),
            Self::Process(p) => {
                let q = p.queries.as_ref().ok_or_else(|| {
                    MissionError::Runtime("the planner takes no region queries".into())
                })?;
                send(q, m, "query", m.seq)?;
                p.wait(m.seq)
            }
        }
    }
}

/// Where the β-field planner runs.
pub enum DeformLink {
    /// In this process.
    Local(Box<DeformState>),
    /// Its own process.
    Process(Box<ProcessLink>),
}

impl DeformLink {
    /// Sends a surface cloud; the answer holds the first push.
    pub fn surface(&mut self, m: &PointCloudMsg) -> Result<TactilePlan, MissionError> {
        match self {
            Self::Local(s) => Ok(s.cloud(m)),
            Self::Process(p) => {
                send(&p.clouds, m, "cloud", m.seq)?;
                p.wait(m.seq)
            }
        }
    }

    /// Sends a push's measurements and the cloud observed during it; the answer holds its β
    /// and the next push, or done.
    pub fn push(
        &mut self,
        touch: &TouchReportMsg,
        cloud: &PointCloudMsg,
    ) -> Result<TactilePlan, MissionError> {
        self.push_report(touch, Some(cloud))
    }

    /// Tells the planner a push could not be made; the answer holds another push, or done.
    pub fn push_failed(&mut self, touch: &TouchReportMsg) -> Result<TactilePlan, MissionError> {
        self.push_report(touch, None)
    }

    fn push_report(
        &mut self,
        touch: &TouchReportMsg,
        cloud: Option<&PointCloudMsg>,
    ) -> Result<TactilePlan, MissionError> {
        match (self, cloud) {
            (Self::Local(s), cloud) => match (s.touch(touch), cloud) {
                (Some(p), _) => Ok(p),
                (None, Some(c)) => Ok(s.cloud(c)),
                (None, None) => Err(MissionError::Runtime(
                    "a held push needs the cloud observed during it".into(),
                )),
            },
            (Self::Process(p), None) => {
                send(&p.touches, touch, "push", touch.seq)?;
                p.wait(touch.seq)
            }
            (Self::Process(p), Some(cloud)) => {
                send(&p.touches, touch, "push", touch.seq)?;
                send(&p.clouds, cloud, "cloud", cloud.seq)?;
                p.wait(cloud.seq)
            }
        }
    }
}
