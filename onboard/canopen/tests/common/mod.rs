//! A controller with CiA 402 drive drivers and simulated drives on one simulated bus, stepped
//! in lock-step like a control loop: read (receive every frame), update, write (RPDOs, SYNC).

#![allow(dead_code)]

use canopen::drive::{
    Cia402Drive, CyclicMode, DriveCommand, DriveConfig, DriveScaling, DriveStatus,
};
use canopen::sync::SyncProducer;
use canopen::{NodeId, TxQueue, io};
use hal::Nanos;
use hal::can::CanController;
use sim_hal::can::{
    BusConfig, NodeHandle, SharedCanNetwork, SimCanNetwork, SimCanPort, SimDrive, SimDriveConfig,
};

/// The scaling of the simulated default drive.
pub fn scaling() -> DriveScaling {
    DriveScaling {
        counts_per_motor_rev: 16_384.0,
        gear_ratio: 50.0,
        rated_torque_nm: 0.32,
    }
}

pub struct Rig {
    pub net: SharedCanNetwork,
    pub port: SimCanPort,
    pub drives: Vec<Cia402Drive>,
    pub sim_nodes: Vec<NodeHandle>,
    pub tx: TxQueue,
    pub sync: SyncProducer,
    pub period_ns: Nanos,
    pub now: Nanos,
    pub status: Vec<DriveStatus>,
}

impl Rig {
    /// Drives at nodes 1.. in `modes`, a loop of `period_ns`, a bus of `seed`.
    pub fn new(modes: &[CyclicMode], period_ns: Nanos, seed: u64) -> Self {
        let mut net = SimCanNetwork::new(BusConfig {
            seed,
            ..BusConfig::default()
        });
        let mut sim_nodes = Vec::new();
        let mut drives = Vec::new();
        for (k, &mode) in modes.iter().enumerate() {
            let id = k as u8 + 1;
            let sim = SimDrive::new(SimDriveConfig::new(id, "sim drive")).expect("valid drive");
            sim_nodes.push(net.add_device(Box::new(sim)));
            drives.push(Cia402Drive::new(DriveConfig::new(
                NodeId::new(id).expect("valid"),
                mode,
                scaling(),
            )));
        }
        let net = SharedCanNetwork::new(net);
        let port = net.port();
        Self {
            port,
            net,
            status: vec![DriveStatus::default(); drives.len()],
            drives,
            sim_nodes,
            tx: TxQueue::new(),
            sync: SyncProducer::new(period_ns, 0, 0),
            period_ns,
            now: 0,
        }
    }

    /// One control cycle with `cmds` (one per drive).
    pub fn cycle(&mut self, cmds: &[DriveCommand]) {
        self.now += self.period_ns;
        let now = self.now;
        self.net.step_to(now);
        let drives = &mut self.drives;
        io::receive(&mut self.port, 256, |r| match r {
            Ok(f) => {
                for d in drives.iter_mut() {
                    if d.on_frame(now, &f) {
                        break;
                    }
                }
            }
            Err(fault) => drives.iter_mut().for_each(|d| d.on_bus_fault(fault)),
        });
        for (k, d) in self.drives.iter_mut().enumerate() {
            self.status[k] = d.update(now, &cmds[k], &mut self.tx);
        }
        if let Some(s) = self.sync.poll(now) {
            self.tx.push(s);
        }
        let _ = self.tx.flush(&mut self.port);
    }

    /// Cycles until `done` or `max` cycles; the cycles taken.
    pub fn run_until(
        &mut self,
        cmds: &[DriveCommand],
        max: usize,
        mut done: impl FnMut(&Self) -> bool,
    ) -> Option<usize> {
        for k in 0..max {
            self.cycle(cmds);
            if done(self) {
                return Some(k + 1);
            }
        }
        None
    }

    pub fn with_sim<R>(&self, k: usize, f: impl FnOnce(&mut SimDrive) -> R) -> R {
        let node = self.sim_nodes[k];
        self.net
            .with(None, |n| n.device_mut::<SimDrive>(node).map(f))
            .expect("a simulated drive")
    }

    pub fn restart_port(&mut self) {
        self.port.restart().expect("restarts");
    }
}

pub fn enable(target: f64) -> DriveCommand {
    DriveCommand {
        enable: true,
        target,
        ..DriveCommand::default()
    }
}
