//! The EPM pulse-driver firmware as an image for QEMU's MPS2-AN386 board (Cortex-M4F).
//!
//! The image is the firmware that would be flashed: the same `epm_firmware` main loop, on a real
//! Cortex-M4F instruction set, its protocol on a real (emulated) UART and its time from a real
//! (emulated) hardware timer. QEMU has no H-bridge or pulse capacitor, so the image's power
//! stage is the circuit model of `sim_epm`, advanced to the timer's time before every pass of
//! the loop; on the flight board [`run`]'s `SimPowerStage` becomes the board's GPIO, ADC and
//! timer-capture peripherals behind the same `epm_firmware::io` traits.
//!
//! Peripherals (QEMU `hw/arm/mps2.c`, ARM's CMSDK): UART0 at `0x4000_4000` (QEMU's first
//! `-serial`), TIMER0 at `0x4000_0000` clocked at the board's 25 MHz. Run it with
//! `-icount shift=0`: one instruction is one nanosecond of board time, so the power-stage model
//! (about 0.1 µs of instructions per simulated µs of pulse) stays ahead of the clock however
//! fast the host is, and runs are repeatable.
#![no_std]
#![warn(missing_docs)]

pub mod cmsdk;

use core::mem::MaybeUninit;

use epm_firmware::{Clock, Config, Firmware, MagnetState, PulseDriver, ResetCause};
use sim_epm::{PlantParams, SimPowerStage};

/// UART0's registers.
pub const UART0_BASE: usize = 0x4000_4000;
/// TIMER0's registers.
pub const TIMER0_BASE: usize = 0x4000_0000;
/// The peripherals' clock, Hz (QEMU's MPS2 `SYSCLK_FRQ`).
pub const PCLK_HZ: u32 = 25_000_000;
/// The UART's rate, baud (`PROTOCOL.md`).
pub const BAUD: u32 = 115_200;

/// The image's firmware: the pulse driver over the simulated power stage, on UART0.
pub type Board = Firmware<SimPowerStage, cmsdk::Uart>;

/// Where the firmware's state lives: in `.bss`, so that the linker counts it as RAM (`size`
/// reports it) and the stack holds only call frames.
static mut FIRMWARE: MaybeUninit<Board> = MaybeUninit::uninit();

/// The main loop: never returns.
///
/// # Safety
///
/// Call once, on the MPS2-AN386 (or a board with CMSDK UART0 and TIMER0 at those addresses):
/// it takes both peripherals over.
pub unsafe fn run() -> ! {
    // SAFETY: the caller guarantees the peripherals exist and nothing else uses them.
    let (uart, mut timer) = unsafe {
        (
            cmsdk::Uart::init(UART0_BASE, PCLK_HZ / BAUD),
            cmsdk::Timer::init(TIMER0_BASE, PCLK_HZ),
        )
    };
    // The emulated board powers up with an empty capacitor and the Alnico demagnetized; the
    // firmware does not know that and reports the magnet unknown until its first pulse.
    let stage = SimPowerStage::new(PlantParams::default(), 0.0, MagnetState::Off);
    let driver = PulseDriver::new(Config::default(), stage, ResetCause::PowerOn);
    // SAFETY: `run` is called once (the caller's promise), so this is the only reference to
    // FIRMWARE that ever exists.
    let fw: &'static mut Board = unsafe {
        let slot = (&raw mut FIRMWARE).cast::<Board>();
        slot.write(Firmware::new(driver, uart));
        &mut *slot
    };
    loop {
        let now = timer.now_us();
        fw.driver_mut().power_mut().advance_to(now);
        fw.step(now);
    }
}
