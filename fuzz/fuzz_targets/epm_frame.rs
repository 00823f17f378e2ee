//! The EPM board's protocol bytes are outside bytes in both directions: what the board reads
//! from its UART (the host's commands, or noise on the line) and what the onboard driver reads
//! from the serial port (the board's replies). Neither side panics, and every message that
//! decodes re-encodes to the same bytes. Seeds: any frames of `epm_firmware::frame::encode_frame`.
#![no_main]

use drivers::epm::{EpmLink, EpmLinkConfig};
use epm_firmware::frame::FrameDecoder;
use epm_firmware::{
    ByteLink, Command, Config, Firmware, LinkError, MagnetState, PulseDriver, Reply, ResetCause,
};
use hal::Device;
use hal::epm::EpmDriver;
use libfuzzer_sys::fuzz_target;
use sim_epm::{PlantParams, SimPowerStage};

/// A link that yields the fuzz input in chunks and takes whatever is written.
struct Input<'a> {
    data: &'a [u8],
    chunk: usize,
}

impl ByteLink for Input<'_> {
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, LinkError> {
        let n = self.chunk.min(buf.len()).min(self.data.len());
        buf[..n].copy_from_slice(&self.data[..n]);
        self.data = &self.data[n..];
        Ok(n)
    }
    fn write(&mut self, bytes: &[u8]) -> Result<usize, LinkError> {
        Ok(bytes.len())
    }
}

fuzz_target!(|data: &[u8]| {
    // The decoders: every frame's message, read as a command and as a reply.
    let mut d = FrameDecoder::new();
    for &b in data {
        if let Some(Ok(m)) = d.push(b) {
            if let Ok(c) = Command::decode(&m) {
                assert_eq!(c.encode(), m);
            }
            if let Ok(r) = Reply::decode(&m) {
                assert_eq!(r.encode(), m);
            }
        }
    }
    let chunk = usize::from(data.first().copied().unwrap_or(1)).max(1);
    // The board reading them: a charged capacitor, so that pulses fire.
    let stage = SimPowerStage::new(PlantParams::default(), 15.0, MagnetState::Off);
    let driver = PulseDriver::new(Config::default(), stage, ResetCause::PowerOn);
    let mut fw = Firmware::new(driver, Input { data, chunk });
    for t in 0..(data.len() as u64 / 4 + 8) {
        let now = t * 700;
        fw.driver_mut().power_mut().advance_to(now);
        fw.step(now);
        assert_eq!(fw.driver().power().bridge_on(), fw.driver().is_pulsing());
    }
    // The onboard driver reading them as the board's replies.
    let mut host = EpmLink::new(Input { data, chunk }, EpmLinkConfig::default());
    let _ = host.activate(0);
    for t in 1..(data.len() as u64 / 4 + 8) {
        let now = t * 10_000_000;
        let _ = host.read_status(now);
        let _ = host.request(hal::epm::EpmCommand::Magnetize, now);
    }
});
