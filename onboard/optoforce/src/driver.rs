//! The sensor on a CAN bus as a `hal::force::ForceSensor`: every read drains the frames that
//! arrived (bounded), averages this cycle's samples, converts counts to newtons with the
//! calibration sheet's sensitivities, subtracts the tare, and says how fresh the result is.
//!
//! Faults, each counted: no frame for `stale_ns` (the sensor fell silent: the reading is
//! stale, then failed as a timeout after `lost_ns`), a status word with a bit of `fault_mask`
//! set (failed as a device fault, the last good value kept), a frame of the sensor's id with
//! the wrong length (`bad_frames`), sample-counter gaps (frames lost on the bus), and bus
//! errors (corrupted frames destroyed by the bus). Nothing allocates.

use hal::can::{AsCanFault, CanBus, CanFrame};
use hal::force::{ForceSensor, SensorHealth, Wrench};
use hal::{Device, ErrorKind, Nanos, Reading};

use hal::force_frame::FrameLayout;

/// Frames one read takes at most (a 1 kHz sensor read by a 250 Hz loop sends 4 per cycle;
/// our bound leaves room for a backlog without letting a babbling node stretch the cycle).
pub const MAX_FRAMES_PER_READ: usize = 64;

/// The driver's set-up.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OptoforceConfig {
    /// The frame layout.
    pub layout: FrameLayout,
    /// Counts per newton of Fx, Fy, Fz (the calibration sheet).
    pub counts_per_n: [f64; 3],
    /// Status bits that mean a fault.
    pub fault_mask: u32,
    /// No frame for this long: the reading is stale, ns.
    pub stale_ns: Nanos,
    /// No frame for this long: the sensor is lost (failed, timeout), ns.
    pub lost_ns: Nanos,
}

/// The driver.
pub struct Optoforce<B> {
    bus: B,
    cfg: OptoforceConfig,
    offset_n: [f64; 3],
    last_n: [f64; 3],
    last_raw_n: [f64; 3],
    last_frame_ns: Option<Nanos>,
    last_counter: Option<u32>,
    status_fault: bool,
    health: SensorHealth,
}

impl<B: CanBus> Optoforce<B> {
    /// A driver for the sensor of `cfg` on `bus`.
    pub fn new(bus: B, cfg: OptoforceConfig) -> Self {
        Self {
            bus,
            cfg,
            offset_n: [0.0; 3],
            last_n: [0.0; 3],
            last_raw_n: [0.0; 3],
            last_frame_ns: None,
            last_counter: None,
            status_fault: false,
            health: SensorHealth::default(),
        }
    }

    /// The bus (a test's fault injection).
    pub fn bus_mut(&mut self) -> &mut B {
        &mut self.bus
    }

    fn on_frame(&mut self, f: &CanFrame, sum: &mut [f64; 3], n: &mut u32) {
        let l = &self.cfg.layout;
        if !l.matches(f) {
            return;
        }
        let Some(s) = l.decode(f) else {
            self.health.bad_frames += 1;
            return;
        };
        self.health.frames += 1;
        if let Some(c) = self.last_counter {
            let m = l.counter_modulus();
            let step = (u64::from(s.counter) + m - u64::from(c)) % m;
            if step != 1 {
                self.health.counter_gaps += 1;
                self.health.frames_missed += step.saturating_sub(1) % m;
            }
        }
        self.last_counter = Some(s.counter);
        if s.status & self.cfg.fault_mask != 0 {
            if !self.status_fault {
                self.health.status_faults += 1;
            }
            self.status_fault = true;
            self.health.last_status = s.status;
            return;
        }
        self.status_fault = false;
        for ((acc, c), k) in sum.iter_mut().zip(s.counts).zip(self.cfg.counts_per_n) {
            *acc += f64::from(c) / k;
        }
        *n += 1;
    }
}

impl<B: CanBus> Device for Optoforce<B> {
    type Error = ErrorKind;

    /// The sensor only measures: nothing to stop.
    fn safe_state(&mut self, _now: Nanos) -> Result<(), ErrorKind> {
        Ok(())
    }
}

impl<B: CanBus> ForceSensor for Optoforce<B> {
    fn read_wrench(&mut self, now: Nanos) -> Reading<Wrench> {
        let mut sum = [0.0; 3];
        let mut n = 0u32;
        for _ in 0..MAX_FRAMES_PER_READ {
            match self.bus.receive() {
                Ok(f) => self.on_frame(&CanFrame::from_frame(&f), &mut sum, &mut n),
                Err(nb::Error::WouldBlock) => break,
                Err(nb::Error::Other(e)) => {
                    let _ = e.fault();
                    self.health.bus_errors += 1;
                }
            }
        }
        if n > 0 {
            self.last_frame_ns = Some(now);
            for (k, total) in sum.iter().enumerate() {
                self.last_raw_n[k] = total / f64::from(n);
                self.last_n[k] = self.last_raw_n[k] - self.offset_n[k];
            }
        } else if self.status_fault {
            self.last_frame_ns = Some(now);
        }
        let w = Wrench {
            force_n: self.last_n,
            torque_nm: [0.0; 3],
        };
        let age = self
            .last_frame_ns
            .map_or(Nanos::MAX, |t| now.saturating_sub(t));
        self.health.stale = age > self.cfg.stale_ns;
        self.health.status_fault = self.status_fault;
        let stamp = self.last_frame_ns.unwrap_or(0);
        if self.status_fault {
            Reading::failed(w, ErrorKind::DeviceFault, stamp)
        } else if age > self.cfg.lost_ns {
            if !self.health.lost {
                self.health.silences += 1;
            }
            self.health.lost = true;
            Reading::failed(w, ErrorKind::Timeout, stamp)
        } else if self.health.stale {
            Reading {
                value: w,
                status: hal::Status::Stale,
                stamp_ns: stamp,
            }
        } else {
            self.health.lost = false;
            Reading::fresh(w, stamp)
        }
    }

    /// Zeroes at the load of the last read (the mean of its samples).
    fn tare(&mut self) -> Result<(), ErrorKind> {
        if self.last_frame_ns.is_none() || self.status_fault {
            return Err(ErrorKind::Timeout);
        }
        self.offset_n = self.last_raw_n;
        self.last_n = [0.0; 3];
        self.health.tares += 1;
        Ok(())
    }

    fn health(&self) -> SensorHealth {
        self.health
    }
}
