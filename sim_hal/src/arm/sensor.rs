//! The simulated Optoforce on the simulated bus: every sample period it sends the frame the
//! robot file's layout describes (the same `hal::force_frame` encoder the driver decodes with),
//! its counts made of the contact force in the sensor frame plus a random-walk drift and white
//! noise (seeded), times its true sensitivities (the calibration sheet's, off by the configured
//! error). Injectable: silence, a status fault.

use canopen::TxQueue;
use hal::Nanos;
use hal::can::CanFrame;
use hal::force_frame::{FrameLayout, Sample};

use crate::can::network::SimCanDevice;
use crate::noise::Gaussian;

/// Set-up of the simulated sensor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimSensorConfig {
    /// Frame layout.
    pub layout: FrameLayout,
    /// True counts per newton (the sheet's times 1 + error).
    pub counts_per_n: [f64; 3],
    /// Sample period, ns.
    pub period_ns: Nanos,
    /// White noise per sample and axis, N.
    pub noise_n: f64,
    /// Random-walk drift, N/√s.
    pub drift_n: f64,
    /// Constant offset at power-on (what a tare removes), N.
    pub offset_n: [f64; 3],
    /// Seed.
    pub seed: u64,
}

/// The simulated sensor.
pub struct SimOptoforce {
    cfg: SimSensorConfig,
    force_n: [f64; 3],
    drift: [f64; 3],
    counter: u32,
    next_ns: Nanos,
    silent: bool,
    status: u32,
    noise: Gaussian,
    sent: u64,
}

impl SimOptoforce {
    /// A sensor that starts streaming one period after time 0.
    pub fn new(cfg: SimSensorConfig) -> Self {
        Self {
            force_n: [0.0; 3],
            drift: [0.0; 3],
            counter: 0,
            next_ns: cfg.period_ns,
            silent: false,
            status: 0,
            noise: Gaussian::new(cfg.seed),
            sent: 0,
            cfg,
        }
    }

    /// The force on the sensor, sensor frame, N (the world sets it).
    pub fn set_force(&mut self, f: [f64; 3]) {
        self.force_n = f;
    }

    /// Silences the sensor (or lets it speak again).
    pub fn set_silent(&mut self, silent: bool) {
        self.silent = silent;
    }

    /// The status word it sends (0: no fault).
    pub fn set_status(&mut self, status: u32) {
        self.status = status;
    }

    /// Frames sent.
    pub fn sent(&self) -> u64 {
        self.sent
    }

    fn frame(&mut self) -> Option<CanFrame> {
        let dt = self.cfg.period_ns as f64 * 1e-9;
        let mut counts = [0i32; 3];
        for (k, c) in counts.iter_mut().enumerate() {
            self.drift[k] += self.cfg.drift_n * dt.sqrt() * self.noise.sample();
            let f = self.force_n[k]
                + self.cfg.offset_n[k]
                + self.drift[k]
                + self.cfg.noise_n * self.noise.sample();
            *c = (f * self.cfg.counts_per_n[k]).round() as i32;
        }
        let s = Sample {
            counter: self.counter,
            status: self.status,
            counts,
        };
        self.counter = ((u64::from(self.counter) + 1) % self.cfg.layout.counter_modulus()) as u32;
        self.cfg.layout.encode(&s)
    }
}

impl SimCanDevice for SimOptoforce {
    fn on_frame(&mut self, _now: Nanos, _frame: &CanFrame, _tx: &mut TxQueue) {}

    fn step(&mut self, now: Nanos, tx: &mut TxQueue) {
        while self.next_ns <= now {
            self.next_ns += self.cfg.period_ns.max(1);
            // The sample is taken (and counted) even when nothing leaves the sensor.
            if let Some(f) = self.frame()
                && !self.silent
            {
                tx.push(f);
                self.sent += 1;
            }
        }
    }

    fn next_wakeup(&self) -> Nanos {
        self.next_ns
    }
}
