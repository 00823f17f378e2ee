//! The X-View planner as its own process (`onboard xview-planner`, DESIGN.md: planners are
//! separate processes): the mission starts it, sends it each trial's database graph and query
//! graph over iceoryx2, and waits for the estimate.

use std::time::{Duration, Instant};

use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use ipc::{IpcNode, SemanticGraphMsg, Transport, XviewEstimate, estimate_status, graph_role};
use planners::xview_service::{estimate_pose, graph_message};
use xview::SemanticGraph;

use super::run::{Estimate, FrameTimesMs};
use crate::children::ChildProcess;
use crate::error::MissionError;
use crate::kinds::ugv::MissionFiles;

/// Wall time one estimate may take. Our choice: a localization takes tens of milliseconds; this
/// covers a loaded machine many times over.
const REPLY_TIMEOUT: Duration = Duration::from_secs(60);

/// The running planner process and this side's endpoints.
pub struct XviewClient {
    planner: ChildProcess,
    _node: IpcNode,
    graphs: Publisher<Transport, SemanticGraphMsg, ()>,
    estimates: Subscriber<Transport, XviewEstimate, ()>,
    seq: u64,
}

impl XviewClient {
    /// Starts the planner for `files`' mission and waits for its first answer.
    pub fn start(files: &MissionFiles) -> Result<Self, MissionError> {
        let setup = files.ipc(crate::paths::run_namespace());
        let node = ipc::open_node(
            &format!("xview-client-{}", std::process::id()),
            setup.config.as_deref(),
        )?;
        let graphs =
            ipc::catalogue::XVIEW_GRAPH.publisher(&node, &setup.namespace, &setup.robot)?;
        let estimates =
            ipc::catalogue::XVIEW_ESTIMATE.subscriber(&node, &setup.namespace, &setup.robot)?;
        let planner = crate::children::start_planner(
            "xview-planner",
            &files.mission_path,
            &setup,
            &[],
            &ipc::catalogue::XVIEW_PING,
            &ipc::catalogue::XVIEW_PONG,
        )?;
        Ok(Self {
            planner,
            _node: node,
            graphs,
            estimates,
            seq: 0,
        })
    }

    fn send(&mut self, graph: &SemanticGraph, role: u32) -> Result<u64, MissionError> {
        self.seq += 1;
        let m = graph_message(graph, role, self.seq).map_err(MissionError::Runtime)?;
        self.graphs
            .send_copy(*m)
            .map_err(|e| MissionError::Runtime(format!("graph {} not sent: {e:?}", self.seq)))?;
        Ok(self.seq)
    }

    /// Sends the database, then the query, and waits for the estimate.
    pub fn localize(
        &mut self,
        database: &SemanticGraph,
        query: &SemanticGraph,
    ) -> Result<Result<Estimate, String>, MissionError> {
        self.send(database, graph_role::DATABASE)?;
        let q = self.send(query, graph_role::QUERY)?;
        let start = Instant::now();
        loop {
            if let Some(e) = self.planner.failure() {
                return Err(e);
            }
            while let Ok(Some(sample)) = self.estimates.receive() {
                let e: XviewEstimate = *sample;
                if e.request_seq == q {
                    return Ok(estimate(&e));
                }
            }
            if start.elapsed() > REPLY_TIMEOUT {
                return Err(MissionError::Runtime(format!(
                    "the X-View planner did not answer query {q} within {REPLY_TIMEOUT:?}"
                )));
            }
            std::thread::sleep(Duration::from_micros(200));
        }
    }
}

fn estimate(e: &XviewEstimate) -> Result<Estimate, String> {
    let reason = match e.status {
        estimate_status::OK => None,
        estimate_status::NO_DATABASE => Some("the planner had no database"),
        estimate_status::BAD_QUERY => Some("the planner refused the query graph"),
        estimate_status::NO_MATCHES => {
            Some("no descriptor match between the query and the database")
        }
        _ => Some("no consensus (RANSAC)"),
    };
    if let Some(r) = reason {
        return Err(format!("{r} (planner process)"));
    }
    let (Some(pose), Some(database_from_query)) = (
        estimate_pose(&e.pose),
        estimate_pose(&e.database_from_query),
    ) else {
        return Err("the planner's pose is not finite".into());
    };
    let t = e.times_ms;
    Ok(Estimate {
        pose,
        database_from_query,
        consistency_m: e.consistency_m,
        inliers: e.inliers as usize,
        matches: e.matches as usize,
        times: FrameTimesMs {
            blob_extraction: t.blob_extraction,
            graph_building: t.graph_building,
            descriptors: t.descriptors,
            matching: t.matching,
            back_end: t.back_end,
            total: t.blob_extraction + t.graph_building + t.descriptors + t.matching + t.back_end,
        },
    })
}
