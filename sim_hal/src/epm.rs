//! The EPM pulse-driver board in simulation: the real firmware (`epm_firmware`) against the
//! simulated power stage (`sim_epm`), behind an in-memory UART.
//!
//! [`SimEpmBoard::new`] returns the board and the host's end of its serial line
//! ([`SimEpmLink`], an `epm_firmware::ByteLink`), so the onboard driver that speaks to the real
//! board over a serial port speaks to this one unchanged. Whoever steps the world calls
//! [`SimEpmBoard::advance_to`] with the simulated time; the board then runs its main loop in
//! passes: every [`SimBoardConfig::idle_step_us`] while idle, every
//! [`SimBoardConfig::pulse_step_us`] while current flows (the firmware ends a pulse at the first
//! pass at or after its width, so that pass length bounds the pulse's timing error). The line
//! carries bytes at the UART's rate: each byte arrives 10 bits after the one before it.

use std::collections::VecDeque;
use std::sync::{Arc, Mutex, MutexGuard};

use epm_firmware::{
    ByteLink, Config, Firmware, LinkError, MagnetState, Micros, PulseDriver, ResetCause,
};
use hal::Nanos;

pub use sim_epm::{PlantFaults, PlantParams, PlantTruth, SimPowerStage};

/// The simulated board's settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimBoardConfig {
    /// The firmware's configuration at power-up.
    pub firmware: Config,
    /// The circuit.
    pub plant: PlantParams,
    /// Capacitor voltage at power-up, V (0: a board that has been off a while).
    pub capacitor_v0: f32,
    /// The Alnico's true state at power-up (the firmware starts not knowing it).
    pub magnet: MagnetState,
    /// Main-loop pass while idle, µs (ours: 250 µs; the UART brings a byte every 87 µs, four
    /// fit the receive FIFO of a typical Cortex-M UART).
    pub idle_step_us: Micros,
    /// Main-loop pass while current flows, µs (ours: 3 µs, the busy loop of a 168 MHz
    /// Cortex-M4 reading two ADC channels and the timer).
    pub pulse_step_us: Micros,
    /// UART rate, baud (8N1: 10 bits a byte; ours: 115 200, see `PROTOCOL.md`).
    pub baud: u32,
}

impl Default for SimBoardConfig {
    fn default() -> Self {
        Self {
            firmware: Config::default(),
            plant: PlantParams::default(),
            capacitor_v0: 0.0,
            magnet: MagnetState::Off,
            idle_step_us: 250,
            pulse_step_us: 3,
            baud: 115_200,
        }
    }
}

/// One direction of the line: bytes with the time they arrive.
#[derive(Debug)]
struct Wire {
    bytes: VecDeque<(u8, Micros)>,
    free_at: Micros,
}

impl Wire {
    /// Room for a few status answers up front, so that steady traffic does not allocate.
    fn new() -> Self {
        Self {
            bytes: VecDeque::with_capacity(512),
            free_at: 0,
        }
    }

    fn send(&mut self, bytes: &[u8], now: Micros, byte_us: Micros) {
        for &b in bytes {
            let at = self.free_at.max(now) + byte_us;
            self.free_at = at;
            self.bytes.push_back((b, at));
        }
    }

    fn receive(&mut self, buf: &mut [u8], now: Micros) -> usize {
        let mut n = 0;
        while n < buf.len() {
            match self.bytes.front() {
                Some(&(b, at)) if at <= now => {
                    buf[n] = b;
                    n += 1;
                    self.bytes.pop_front();
                }
                _ => break,
            }
        }
        n
    }
}

#[derive(Debug)]
struct Line {
    now_us: Micros,
    byte_us: Micros,
    up: bool,
    lose_to_host: usize,
    to_board: Wire,
    to_host: Wire,
}

impl Line {
    /// Bytes that have arrived at the board (`to_host` false) or at the host.
    fn receive(&mut self, to_host: bool, buf: &mut [u8]) -> usize {
        let now = self.now_us;
        let wire = if to_host {
            &mut self.to_host
        } else {
            &mut self.to_board
        };
        wire.receive(buf, now)
    }

    /// Sends towards the host (`to_host`) or the board; a cut line loses them, and so do the
    /// bytes [`SimEpmBoard::lose_replies`] asked to lose.
    fn send(&mut self, to_host: bool, mut bytes: &[u8]) {
        if to_host {
            let lost = self.lose_to_host.min(bytes.len());
            self.lose_to_host -= lost;
            bytes = &bytes[lost..];
        }
        if self.up {
            let (now, byte_us) = (self.now_us, self.byte_us);
            let wire = if to_host {
                &mut self.to_host
            } else {
                &mut self.to_board
            };
            wire.send(bytes, now, byte_us);
        }
    }
}

fn lock(line: &Mutex<Line>) -> MutexGuard<'_, Line> {
    // A panic while holding the lock cannot leave the queues inconsistent; go on.
    line.lock().unwrap_or_else(|e| e.into_inner())
}

/// The host's end of the board's serial line.
#[derive(Debug, Clone)]
pub struct SimEpmLink(Arc<Mutex<Line>>);

impl ByteLink for SimEpmLink {
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, LinkError> {
        Ok(lock(&self.0).receive(true, buf))
    }

    fn write(&mut self, bytes: &[u8]) -> Result<usize, LinkError> {
        lock(&self.0).send(false, bytes);
        Ok(bytes.len())
    }
}

/// The board's UART.
#[derive(Debug)]
pub struct BoardUart(Arc<Mutex<Line>>);

impl ByteLink for BoardUart {
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, LinkError> {
        Ok(lock(&self.0).receive(false, buf))
    }

    fn write(&mut self, bytes: &[u8]) -> Result<usize, LinkError> {
        lock(&self.0).send(true, bytes);
        Ok(bytes.len())
    }
}

/// The simulated board: firmware, power stage and the board's end of the line.
pub struct SimEpmBoard {
    fw: Firmware<SimPowerStage, BoardUart>,
    line: Arc<Mutex<Line>>,
    now_us: Micros,
    config: SimBoardConfig,
}

impl SimEpmBoard {
    /// A board just powered up at time 0, and the host's end of its serial line.
    pub fn new(config: SimBoardConfig) -> (Self, SimEpmLink) {
        let line = Arc::new(Mutex::new(Line {
            now_us: 0,
            byte_us: (10_000_000 / u64::from(config.baud.max(1))).max(1),
            up: true,
            lose_to_host: 0,
            to_board: Wire::new(),
            to_host: Wire::new(),
        }));
        let stage = SimPowerStage::new(config.plant, config.capacitor_v0, config.magnet);
        let driver = PulseDriver::new(config.firmware, stage, ResetCause::PowerOn);
        let fw = Firmware::new(driver, BoardUart(line.clone()));
        let board = Self {
            fw,
            line: line.clone(),
            now_us: 0,
            config,
        };
        (board, SimEpmLink(line))
    }

    /// Runs the board's main loop up to the simulated time `now`.
    pub fn advance_to(&mut self, now: Nanos) {
        let target = now / 1_000;
        while self.now_us < target {
            let busy =
                self.fw.driver().is_pulsing() || self.fw.driver().power().coil_current_a() != 0.0;
            let step = if busy {
                self.config.pulse_step_us
            } else {
                self.config.idle_step_us
            };
            self.now_us = (self.now_us + step.max(1)).min(target);
            lock(&self.line).now_us = self.now_us;
            self.fw.driver_mut().power_mut().advance_to(self.now_us);
            self.fw.step(self.now_us);
        }
    }

    /// Cuts (`false`) or restores the serial line; bytes sent while it is cut are lost.
    pub fn set_link_up(&mut self, up: bool) {
        lock(&self.line).up = up;
    }

    /// Loses the next `n` bytes the board sends (a reply damaged beyond recognition).
    pub fn lose_replies(&mut self, n: usize) {
        lock(&self.line).lose_to_host += n;
    }

    /// The firmware, to inspect what the board believes.
    pub fn firmware(&self) -> &Firmware<SimPowerStage, BoardUart> {
        &self.fw
    }

    /// The power stage.
    pub fn power(&self) -> &SimPowerStage {
        self.fw.driver().power()
    }

    /// The power stage, to inject faults.
    pub fn power_mut(&mut self) -> &mut SimPowerStage {
        self.fw.driver_mut().power_mut()
    }

    /// The power stage's true state and last pulse (ground truth, for metrics only).
    pub fn truth(&self) -> PlantTruth {
        self.power().truth()
    }

    /// The board's time, µs.
    pub fn now_us(&self) -> Micros {
        self.now_us
    }
}

#[cfg(test)]
#[path = "epm_tests.rs"]
mod tests;
