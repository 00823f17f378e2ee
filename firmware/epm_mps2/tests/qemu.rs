//! The Cortex-M image in QEMU (`qemu-system-arm -M mps2-an386`), driven over its emulated
//! UART: the firmware that would be flashed is the firmware tested.
//!
//! Needs `qemu-system-arm` on PATH and the image built first (`.ci/run` does both):
//! `cargo build -p epm_mps2 --target thumbv7em-none-eabihf --profile firmware`. Without either,
//! each test prints one line saying why it was skipped and passes. `EPM_MPS2_ELF` overrides the
//! image's path; `--nocapture` shows the measured numbers (pulse width, stack, wall time).

use std::io::{BufRead, BufReader, Read, Write};
use std::os::unix::net::UnixStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command as Process, Stdio};
use std::time::{Duration, Instant};

use epm_firmware::frame::{FrameDecoder, encode_frame};
use epm_firmware::message::flags;
use epm_firmware::{Command, Faults, MagnetState, Param, Polarity, Refusal, Reply};

/// The top of the image's RAM (memory.x) and how much of it below the top the test reads back
/// to find the stack's high-water mark.
const STACK_TOP: u32 = 0x2040_0000;
const STACK_WINDOW: u32 = 16 * 1024;

fn image() -> PathBuf {
    if let Some(p) = std::env::var_os("EPM_MPS2_ELF") {
        return p.into();
    }
    let target = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../../target"));
    target.join("thumbv7em-none-eabihf/firmware/epm_mps2")
}

fn qemu_binary() -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .map(|d| d.join("qemu-system-arm"))
        .find(|p| p.is_file())
}

struct Qemu {
    child: Child,
    uart: UnixStream,
    dir: PathBuf,
    decoder: FrameDecoder,
    seq: u8,
    started: Instant,
}

impl Qemu {
    /// Boots the image, or says why it cannot and returns `None`.
    fn start(name: &str) -> Option<Self> {
        let Some(qemu) = qemu_binary() else {
            eprintln!(
                "{name}: SKIPPED: qemu-system-arm not on PATH (apt-get install qemu-system-arm)"
            );
            return None;
        };
        let elf = image();
        if !elf.is_file() {
            eprintln!(
                "{name}: SKIPPED: no image at {} (cargo build -p epm_mps2 --target \
                 thumbv7em-none-eabihf --profile firmware)",
                elf.display()
            );
            return None;
        }
        let dir = std::env::temp_dir().join(format!("epm_qemu_{}_{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("temp dir");
        let sock = dir.join("uart.sock");
        let started = Instant::now();
        // QEMU listens on the UART's socket and the test connects. (The other way round, QEMU
        // as the client of a socket the test listens on, QEMU 7.2 never passed bytes on.)
        let mut child = Process::new(qemu)
            .args(["-M", "mps2-an386", "-nodefaults", "-display", "none"])
            // One instruction is 1 ns of board time: see epm_mps2's crate docs.
            .args(["-icount", "shift=0,sleep=off"])
            .arg("-chardev")
            .arg(format!(
                "socket,id=uart0,path={},server=on,wait=off",
                sock.display()
            ))
            .args(["-serial", "chardev:uart0"])
            .arg("-monitor")
            .arg(format!(
                "unix:{},server=on,wait=off",
                dir.join("mon.sock").display()
            ))
            .arg("-kernel")
            .arg(&elf)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("qemu-system-arm starts");
        let uart = loop {
            match UnixStream::connect(&sock) {
                Ok(s) => break s,
                Err(_) => {
                    if let Ok(Some(status)) = child.try_wait() {
                        let mut err = String::new();
                        if let Some(mut e) = child.stderr.take() {
                            let _ = e.read_to_string(&mut err);
                        }
                        panic!("qemu exited with {status}: {err}");
                    }
                    assert!(
                        started.elapsed() < Duration::from_secs(20),
                        "qemu never listened"
                    );
                    std::thread::sleep(Duration::from_millis(10));
                }
            }
        };
        uart.set_read_timeout(Some(Duration::from_millis(20)))
            .expect("timeout");
        eprintln!("{name}: qemu connected after {:?}", started.elapsed());
        Some(Self {
            child,
            uart,
            dir,
            decoder: FrameDecoder::new(),
            seq: 0,
            started,
        })
    }

    /// Sends a command and collects `n` replies to it (5 s wall-clock limit).
    fn ask(&mut self, n: usize, make: impl FnOnce(u8) -> Command) -> Vec<Reply> {
        self.seq = self.seq.wrapping_add(1);
        let seq = self.seq;
        self.send_raw(&encode_frame(&make(seq).encode()));
        let deadline = Instant::now() + Duration::from_secs(5);
        let mut out = Vec::new();
        while out.len() < n {
            assert!(Instant::now() < deadline, "no reply to seq {seq}: {out:?}");
            let mut buf = [0u8; 64];
            let got = match self.uart.read(&mut buf) {
                Ok(0) => panic!("qemu closed the UART"),
                Ok(k) => k,
                Err(e)
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                    ) =>
                {
                    0
                }
                Err(e) => panic!("uart: {e}"),
            };
            for &b in &buf[..got] {
                if let Some(Ok(m)) = self.decoder.push(b) {
                    let r = Reply::decode(&m).expect("the image sends known replies");
                    if r.seq() == seq {
                        out.push(r);
                    }
                }
            }
        }
        out
    }

    fn send_raw(&mut self, bytes: &[u8]) {
        self.uart.write_all(bytes).expect("uart write");
    }

    fn one(&mut self, make: impl FnOnce(u8) -> Command) -> Reply {
        self.ask(1, make)[0]
    }

    fn status(&mut self) -> [Reply; 4] {
        let r = self.ask(4, |seq| Command::Status { seq });
        [r[0], r[1], r[2], r[3]]
    }

    fn set(&mut self, p: Param, value: u32) {
        let r = self.one(|seq| Command::SetParam {
            seq,
            param: p as u8,
            value,
        });
        assert!(matches!(r, Reply::Ack { .. }), "{p:?} = {value}: {r:?}");
    }

    fn pulse(&mut self, polarity: Polarity) -> Reply {
        self.one(|seq| Command::Pulse { seq, polarity })
    }

    /// Polls status until `pred` holds (60 s wall-clock limit).
    fn wait_for(&mut self, what: &str, pred: impl Fn(&[Reply; 4]) -> bool) -> [Reply; 4] {
        let t = Instant::now();
        loop {
            let s = self.status();
            if pred(&s) {
                return s;
            }
            assert!(t.elapsed() < Duration::from_secs(60), "never {what}: {s:?}");
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// Reads the stack window through QEMU's monitor and returns how deep the stack went.
    fn stack_high_water(&mut self) -> u32 {
        let mon = UnixStream::connect(self.dir.join("mon.sock")).expect("monitor");
        mon.set_read_timeout(Some(Duration::from_secs(5)))
            .expect("timeout");
        let mut w = mon.try_clone().expect("clone");
        let words = STACK_WINDOW / 4;
        writeln!(w, "xp /{words}xw 0x{:08x}", STACK_TOP - STACK_WINDOW).expect("monitor write");
        let mut lowest_used = STACK_TOP;
        let mut seen = 0;
        for line in BufReader::new(mon).lines() {
            let Ok(line) = line else { break };
            let Some((addr, rest)) = line.trim().split_once(": ") else {
                continue;
            };
            let Ok(addr) = u64::from_str_radix(addr.trim_start_matches("0x"), 16) else {
                continue;
            };
            let addr = addr as u32;
            for (i, word) in rest.split_whitespace().enumerate() {
                seen += 1;
                if word != "0xcccccccc" {
                    lowest_used = lowest_used.min(addr + 4 * i as u32);
                }
            }
            if seen >= words {
                break;
            }
        }
        assert_eq!(seen, words, "the monitor answered the whole window");
        STACK_TOP - lowest_used
    }
}

impl Drop for Qemu {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

fn status_of(s: &[Reply; 4]) -> (MagnetState, u8, Faults, u16) {
    match s[0] {
        Reply::Status {
            magnet,
            flags,
            faults,
            capacitor_mv,
            ..
        } => (magnet, flags, faults, capacitor_mv),
        other => panic!("status first: {other:?}"),
    }
}

fn ready(s: &[Reply; 4]) -> bool {
    status_of(s).1 & flags::READY != 0
}

#[test]
fn qemu_boot_refuses_an_uncharged_pulse_and_counts_garbage() {
    let Some(mut q) = Qemu::start("boot") else {
        return;
    };
    let s = q.status();
    assert_eq!(status_of(&s), (MagnetState::Unknown, 0, Faults::NONE, 0));
    assert!(matches!(
        q.pulse(Polarity::Magnetize),
        Reply::Nack {
            reason: Refusal::NotCharged,
            detail: 0,
            ..
        }
    ));
    assert!(matches!(
        q.one(|seq| Command::GetParam {
            seq,
            param: Param::ReadyMv as u8
        }),
        Reply::ParamValue { value: 14_282, .. }
    ));
    // A damaged frame and noise: counted, and the next command is answered.
    let mut bad = encode_frame(&Command::Status { seq: 99 }.encode()).to_vec();
    bad[1] ^= 0x08;
    q.send_raw(&bad);
    q.send_raw(&[0x33; 40]);
    q.send_raw(&[0]);
    let s = q.status();
    assert!(
        matches!(
            s[2],
            Reply::Counters {
                bad_frames: 2,
                pulses: 0,
                ..
            }
        ),
        "{s:?}"
    );
    eprintln!("boot: done after {:?}", q.started.elapsed());
}

#[test]
fn qemu_charge_pulse_interlocks_and_timing() {
    let Some(mut q) = Qemu::start("pulse") else {
        return;
    };
    assert!(matches!(
        q.one(|seq| Command::SetCharging { seq, on: true }),
        Reply::Ack { .. }
    ));
    let t = Instant::now();
    q.wait_for("ready", ready);
    eprintln!(
        "pulse: charged to the ready voltage in {:?} wall time",
        t.elapsed()
    );
    assert!(matches!(q.pulse(Polarity::Magnetize), Reply::Ack { .. }));
    let s = q.wait_for("pulse done", |s| status_of(s).1 & flags::PULSING == 0);
    assert_eq!(status_of(&s).0, MagnetState::On);
    let Reply::Energy { last_mj, .. } = s[1] else {
        panic!("{s:?}")
    };
    let Reply::LastPulse {
        width_us,
        peak_10ma,
        ..
    } = s[3]
    else {
        panic!("{s:?}")
    };
    eprintln!(
        "pulse: width {width_us} µs (configured 2500), peak {:.2} A, energy {last_mj} mJ",
        f64::from(peak_10ma) / 100.0
    );
    assert!((2_500..2_500 + 100).contains(&width_us), "{width_us} µs");
    assert!((7_000..8_000).contains(&peak_10ma), "{peak_10ma}");
    assert!((2_300..2_800).contains(&last_mj), "{last_mj} mJ");
    // Recharged in about 0.5 s, but the 1 s interval has not passed.
    q.wait_for("recharged", ready);
    assert!(matches!(
        q.pulse(Polarity::Demagnetize),
        Reply::Nack {
            reason: Refusal::TooSoon,
            ..
        }
    ));
    // The duty limit: 6 J allows two pulses' heat, not a third pulse's 3 J on top.
    q.set(Param::MinIntervalMs, 0);
    q.set(Param::HeatCapacityMj, 6_000);
    let mut fired = 1;
    let refusal = loop {
        q.wait_for("recharged", ready);
        match q.pulse(Polarity::Demagnetize) {
            Reply::Ack { .. } => fired += 1,
            Reply::Nack { reason, .. } => break reason,
            other => panic!("{other:?}"),
        }
        q.wait_for("pulse done", |s| status_of(s).1 & flags::PULSING == 0);
        assert!(fired < 5, "the duty limit never refused");
    };
    assert_eq!(refusal, Refusal::Duty);
    assert_eq!(fired, 2, "pulses before the duty limit refused");
    let s = q.status();
    assert_eq!(status_of(&s).0, MagnetState::Off);
    assert!(matches!(s[2], Reply::Counters { pulses: 2, .. }));
    let stack = q.stack_high_water();
    eprintln!(
        "pulse: stack high-water mark {stack} bytes; done after {:?}",
        q.started.elapsed()
    );
    assert!(stack > 0 && stack < STACK_WINDOW, "{stack}");
}

#[test]
fn qemu_faults_latch_until_cleared() {
    let Some(mut q) = Qemu::start("faults") else {
        return;
    };
    q.set(Param::MinIntervalMs, 0);
    // Over-current: a trip below the pulse's 77 A peak (nominal lowered to keep it valid).
    q.set(Param::NominalCurrentMa, 40_000);
    q.set(Param::TripCurrentMa, 50_000);
    q.one(|seq| Command::SetCharging { seq, on: true });
    q.wait_for("ready", ready);
    assert!(matches!(q.pulse(Polarity::Magnetize), Reply::Ack { .. }));
    let s = q.wait_for("a fault", |s| !status_of(s).2.is_empty());
    let (magnet, f, faults, _) = status_of(&s);
    assert_eq!(
        (magnet, faults),
        (MagnetState::Unknown, Faults::OVER_CURRENT)
    );
    assert_eq!(
        f & (flags::CHARGE_ENABLED | flags::CHARGER_ON),
        0,
        "charging dropped"
    );
    assert!(matches!(
        q.pulse(Polarity::Magnetize),
        Reply::Nack {
            reason: Refusal::Faulted,
            detail: 1,
            ..
        }
    ));
    assert!(matches!(
        q.one(|seq| Command::SetCharging { seq, on: true }),
        Reply::Nack {
            reason: Refusal::Faulted,
            ..
        }
    ));
    assert!(matches!(
        q.one(|seq| Command::ClearFaults { seq }),
        Reply::Ack { .. }
    ));
    assert_eq!(status_of(&q.status()).2, Faults::NONE);
    // Not charging: after a full pulse the charger needs about 0.5 s to get back to the ready
    // voltage; a 10 ms charge timeout cannot be met.
    q.set(Param::TripCurrentMa, 100_000);
    q.set(Param::NominalCurrentMa, 80_000);
    q.one(|seq| Command::SetCharging { seq, on: true });
    q.wait_for("ready", ready);
    assert!(matches!(q.pulse(Polarity::Demagnetize), Reply::Ack { .. }));
    q.wait_for("pulse done", |s| status_of(s).1 & flags::PULSING == 0);
    q.set(Param::ChargeTimeoutMs, 10);
    let s = q.wait_for("a fault", |s| !status_of(s).2.is_empty());
    assert_eq!(status_of(&s).2, Faults::NOT_CHARGING);
    assert!(matches!(
        q.one(|seq| Command::ClearFaults { seq }),
        Reply::Ack { .. }
    ));
    eprintln!("faults: done after {:?}", q.started.elapsed());
}
