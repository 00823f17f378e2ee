//! ARM CMSDK APB UART and timer, the MPS2 board's peripherals, behind the firmware's traits.
//!
//! Register layouts from ARM's Cortex-M System Design Kit technical reference (as QEMU's
//! `hw/char/cmsdk-apb-uart.c` and `hw/timer/cmsdk-apb-timer.c` model them). Registers are
//! reached with volatile reads and writes at fixed addresses; the types own their peripheral.

use epm_firmware::{ByteLink, Clock, LinkError, Micros};

const UART_DATA: usize = 0x00;
const UART_STATE: usize = 0x04;
const UART_CTRL: usize = 0x08;
const UART_BAUDDIV: usize = 0x10;
const STATE_TX_FULL: u32 = 1 << 0;
const STATE_RX_FULL: u32 = 1 << 1;
const STATE_RX_OVERRUN: u32 = 1 << 3;
const CTRL_TX_EN: u32 = 1 << 0;
const CTRL_RX_EN: u32 = 1 << 1;

const TIMER_CTRL: usize = 0x00;
const TIMER_VALUE: usize = 0x04;
const TIMER_RELOAD: usize = 0x08;
const TIMER_ENABLE: u32 = 1 << 0;

/// Reads a 32-bit register.
///
/// # Safety
///
/// `addr` must be a readable device register.
unsafe fn read(addr: usize) -> u32 {
    // SAFETY: the caller guarantees the address.
    unsafe { core::ptr::read_volatile(addr as *const u32) }
}

/// Writes a 32-bit register.
///
/// # Safety
///
/// `addr` must be a writable device register.
unsafe fn write(addr: usize, value: u32) {
    // SAFETY: the caller guarantees the address.
    unsafe { core::ptr::write_volatile(addr as *mut u32, value) }
}

/// A CMSDK APB UART, polled: one byte of receive buffer, one of transmit.
#[derive(Debug)]
pub struct Uart {
    base: usize,
}

impl Uart {
    /// Enables the UART at `base` with the clock divider `bauddiv` (PCLK / baud).
    ///
    /// # Safety
    ///
    /// `base` must be a CMSDK UART that nothing else uses.
    pub unsafe fn init(base: usize, bauddiv: u32) -> Self {
        // SAFETY: the caller guarantees the peripheral.
        unsafe {
            write(base + UART_CTRL, 0);
            write(base + UART_BAUDDIV, bauddiv.max(16));
            write(base + UART_CTRL, CTRL_TX_EN | CTRL_RX_EN);
            // Drop a stale byte. In QEMU this read also tells the character backend that the
            // UART takes input now: bytes that arrived before RX was enabled stay queued in
            // the backend, and without a read of DATA it never offers them again.
            let _ = read(base + UART_DATA);
        }
        Self { base }
    }

    fn state(&self) -> u32 {
        // SAFETY: `self` owns a CMSDK UART (see `init`).
        unsafe { read(self.base + UART_STATE) }
    }
}

impl ByteLink for Uart {
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, LinkError> {
        let mut n = 0;
        while n < buf.len() && self.state() & STATE_RX_FULL != 0 {
            // SAFETY: as in `state`; reading DATA takes the byte and clears RX_FULL.
            buf[n] = unsafe { read(self.base + UART_DATA) } as u8;
            n += 1;
        }
        if self.state() & STATE_RX_OVERRUN != 0 {
            // SAFETY: as in `state`; writing the bit back clears it.
            unsafe { write(self.base + UART_STATE, STATE_RX_OVERRUN) };
            return Err(LinkError::Overrun);
        }
        Ok(n)
    }

    fn write(&mut self, bytes: &[u8]) -> Result<usize, LinkError> {
        let mut n = 0;
        while n < bytes.len() && self.state() & STATE_TX_FULL == 0 {
            // SAFETY: as in `state`.
            unsafe { write(self.base + UART_DATA, u32::from(bytes[n])) };
            n += 1;
        }
        Ok(n)
    }
}

/// A CMSDK APB timer counting down from `u32::MAX` at PCLK, extended to 64 bits in software
/// (read it at least once per 2³² ticks, 171 s at 25 MHz; the main loop reads it every pass).
#[derive(Debug)]
pub struct Timer {
    base: usize,
    ticks_per_us: u64,
    last: u32,
    ticks: u64,
}

impl Timer {
    /// Starts the timer at `base`, counting at `pclk_hz`.
    ///
    /// # Safety
    ///
    /// `base` must be a CMSDK timer that nothing else uses.
    pub unsafe fn init(base: usize, pclk_hz: u32) -> Self {
        // SAFETY: the caller guarantees the peripheral.
        unsafe {
            write(base + TIMER_CTRL, 0);
            write(base + TIMER_RELOAD, u32::MAX);
            write(base + TIMER_VALUE, u32::MAX);
            write(base + TIMER_CTRL, TIMER_ENABLE);
        }
        Self {
            base,
            ticks_per_us: u64::from(pclk_hz / 1_000_000).max(1),
            last: u32::MAX,
            ticks: 0,
        }
    }
}

impl Clock for Timer {
    fn now_us(&mut self) -> Micros {
        // SAFETY: `self` owns a CMSDK timer (see `init`).
        let v = unsafe { read(self.base + TIMER_VALUE) };
        // A down-counter: the ticks since the last read, across one reload.
        self.ticks += u64::from(self.last.wrapping_sub(v));
        self.last = v;
        self.ticks / self.ticks_per_us
    }
}
