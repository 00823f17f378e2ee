//! The MPS2-AN386 image's entry point (cortex-m-rt); on the host a stub that says how to build
//! the real one.
#![cfg_attr(target_os = "none", no_std)]
#![cfg_attr(target_os = "none", no_main)]

#[cfg(target_os = "none")]
mod image {
    use cortex_m_rt::entry;

    #[entry]
    fn main() -> ! {
        // SAFETY: the image runs on the MPS2-AN386 and this is the only user of its UART0 and
        // TIMER0.
        unsafe { epm_mps2::run() }
    }

    /// A panic resets the board, as the flight firmware would: the bridge's pins return to off
    /// at reset and the firmware comes back with the magnet unknown.
    #[panic_handler]
    fn panic(_: &core::panic::PanicInfo) -> ! {
        cortex_m::peripheral::SCB::sys_reset()
    }
}

#[cfg(not(target_os = "none"))]
fn main() {
    eprintln!(
        "epm_mps2 is Cortex-M firmware: cargo build -p epm_mps2 --target thumbv7em-none-eabihf \
         --profile firmware, then run it in qemu-system-arm -M mps2-an386 (see firmware/epm/README.md)"
    );
    std::process::exit(2);
}
