//! Test doubles: a scripted power stage and an in-memory link.
#![allow(dead_code)]

use std::collections::VecDeque;

use epm_firmware::{ByteLink, CapacitorAdc, Charger, HBridge, LinkError, Polarity};

/// A power stage whose readings the test sets and whose outputs it inspects.
#[derive(Debug, Default)]
pub struct FakeStage {
    pub capacitor_mv: u32,
    pub current_ma: i32,
    pub fault: bool,
    pub driving: Option<Polarity>,
    pub charger_on: bool,
    pub drives: u32,
}

impl FakeStage {
    pub fn charged() -> Self {
        Self {
            capacitor_mv: 15_000,
            ..Self::default()
        }
    }
}

impl HBridge for FakeStage {
    fn drive(&mut self, polarity: Polarity) {
        self.driving = Some(polarity);
        self.drives += 1;
        self.current_ma = match polarity {
            Polarity::Magnetize => 80_000,
            Polarity::Demagnetize => -80_000,
        };
    }
    fn off(&mut self) {
        self.driving = None;
        self.current_ma = 0;
    }
    fn coil_current_ma(&mut self) -> i32 {
        self.current_ma
    }
    fn fault(&mut self) -> bool {
        self.fault
    }
}

impl CapacitorAdc for FakeStage {
    fn capacitor_mv(&mut self) -> u32 {
        self.capacitor_mv
    }
}

impl Charger for FakeStage {
    fn set_enabled(&mut self, on: bool) {
        self.charger_on = on;
    }
}

/// Both directions of a byte link in memory: the test writes `rx`, the board writes `tx`.
#[derive(Debug, Default)]
pub struct MemLink {
    pub rx: VecDeque<u8>,
    pub tx: Vec<u8>,
    /// Bytes the board may write before the link is full (`usize::MAX`: unbounded).
    pub tx_room: usize,
}

impl MemLink {
    pub fn new() -> Self {
        Self {
            tx_room: usize::MAX,
            ..Self::default()
        }
    }
}

impl ByteLink for MemLink {
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, LinkError> {
        let n = buf.len().min(self.rx.len());
        for b in buf.iter_mut().take(n) {
            *b = self.rx.pop_front().unwrap_or(0);
        }
        Ok(n)
    }
    fn write(&mut self, bytes: &[u8]) -> Result<usize, LinkError> {
        let n = bytes.len().min(self.tx_room.saturating_sub(self.tx.len()));
        self.tx.extend_from_slice(&bytes[..n]);
        Ok(n)
    }
}
