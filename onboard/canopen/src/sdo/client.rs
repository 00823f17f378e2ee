//! The SDO client: one expedited or segmented transfer at a time, driven frame by frame, with a
//! timeout; never blocks, never allocates.

use hal::Nanos;

use super::codec::{ClientMsg, ServerMsg};
use super::{AbortCode, MAX_TRANSFER};

/// Why a transfer failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SdoError {
    /// The server (or the client itself, for a protocol error) aborted with this code.
    Abort {
        /// Object index.
        index: u16,
        /// Sub-index.
        sub: u8,
        /// The abort code.
        code: AbortCode,
    },
    /// No response within the timeout.
    Timeout {
        /// Object index.
        index: u16,
        /// Sub-index.
        sub: u8,
    },
    /// A transfer is already under way.
    Busy,
    /// The value is longer than one transfer moves ([`MAX_TRANSFER`]).
    TooLong,
}

/// What the caller does after feeding the client.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SdoStep {
    /// Nothing to send; the transfer is under way (or there is none).
    Wait,
    /// Send these eight bytes to the server (COB-ID 0x600 + node).
    Send([u8; 8]),
    /// The transfer finished; an upload's value is in [`SdoClient::value`].
    Done,
    /// The transfer failed; send the bytes (an abort to the server) if there are any.
    Failed(SdoError, Option<[u8; 8]>),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Phase {
    Idle,
    DownloadInit,
    DownloadSegments { toggle: bool, pos: usize },
    UploadInit,
    UploadSegments { toggle: bool },
}

/// An SDO client of one server.
#[derive(Debug, Clone)]
pub struct SdoClient {
    timeout_ns: Nanos,
    phase: Phase,
    index: u16,
    sub: u8,
    sent_ns: Nanos,
    buf: [u8; MAX_TRANSFER],
    len: usize,
}

impl SdoClient {
    /// A client whose transfers fail after `timeout_ns` without a response.
    pub const fn new(timeout_ns: Nanos) -> Self {
        Self {
            timeout_ns,
            phase: Phase::Idle,
            index: 0,
            sub: 0,
            sent_ns: 0,
            buf: [0; MAX_TRANSFER],
            len: 0,
        }
    }

    /// True while a transfer is under way.
    pub fn busy(&self) -> bool {
        self.phase != Phase::Idle
    }

    /// The value of the last finished upload.
    pub fn value(&self) -> &[u8] {
        &self.buf[..self.len]
    }

    /// Abandons a transfer without telling the server (the node is being reset anyway).
    pub fn cancel(&mut self) {
        self.phase = Phase::Idle;
    }

    /// Starts writing `data` to (index, sub): expedited up to four bytes, segmented above.
    pub fn download(
        &mut self,
        now: Nanos,
        index: u16,
        sub: u8,
        data: &[u8],
    ) -> Result<[u8; 8], SdoError> {
        if self.busy() {
            return Err(SdoError::Busy);
        }
        if data.len() > MAX_TRANSFER {
            return Err(SdoError::TooLong);
        }
        self.begin(now, index, sub, Phase::DownloadInit);
        self.buf[..data.len()].copy_from_slice(data);
        self.len = data.len();
        let (mut d, len, size) = ([0u8; 4], data.len(), data.len() as u32);
        if (1..=4).contains(&len) {
            d[..len].copy_from_slice(data);
            Ok(ClientMsg::InitiateDownload {
                index,
                sub,
                data: d,
                len: len as u8,
                size: 0,
            }
            .encode())
        } else {
            Ok(ClientMsg::InitiateDownload {
                index,
                sub,
                data: d,
                len: 0,
                size,
            }
            .encode())
        }
    }

    /// Starts reading (index, sub).
    pub fn upload(&mut self, now: Nanos, index: u16, sub: u8) -> Result<[u8; 8], SdoError> {
        if self.busy() {
            return Err(SdoError::Busy);
        }
        self.begin(now, index, sub, Phase::UploadInit);
        self.len = 0;
        Ok(ClientMsg::InitiateUpload { index, sub }.encode())
    }

    fn begin(&mut self, now: Nanos, index: u16, sub: u8, phase: Phase) {
        self.phase = phase;
        self.index = index;
        self.sub = sub;
        self.sent_ns = now;
    }

    /// Fails the transfer after its timeout (call every cycle).
    pub fn poll(&mut self, now: Nanos) -> SdoStep {
        if self.busy() && now.saturating_sub(self.sent_ns) > self.timeout_ns {
            let (index, sub) = (self.index, self.sub);
            self.phase = Phase::Idle;
            let abort = ClientMsg::Abort {
                index,
                sub,
                code: AbortCode::Timeout,
            }
            .encode();
            return SdoStep::Failed(SdoError::Timeout { index, sub }, Some(abort));
        }
        SdoStep::Wait
    }

    /// Feeds one response (the data bytes of a frame from 0x580 + node).
    pub fn on_response(&mut self, now: Nanos, data: &[u8]) -> SdoStep {
        if !self.busy() {
            return SdoStep::Wait;
        }
        let (index, sub) = (self.index, self.sub);
        let fail = |this: &mut Self, code: AbortCode| {
            this.phase = Phase::Idle;
            let abort = ClientMsg::Abort { index, sub, code }.encode();
            SdoStep::Failed(SdoError::Abort { index, sub, code }, Some(abort))
        };
        let msg = match ServerMsg::decode(data) {
            Ok(m) => m,
            Err(code) => return fail(self, code),
        };
        self.sent_ns = now;
        match (self.phase, msg) {
            (_, ServerMsg::Abort { code, .. }) => {
                self.phase = Phase::Idle;
                SdoStep::Failed(SdoError::Abort { index, sub, code }, None)
            }
            (Phase::DownloadInit, ServerMsg::DownloadAck { index: i, sub: s })
                if (i, s) == (index, sub) =>
            {
                if (1..=4).contains(&self.len) {
                    self.phase = Phase::Idle;
                    SdoStep::Done
                } else {
                    self.next_download_segment(false, 0)
                }
            }
            (
                Phase::DownloadSegments { toggle, pos },
                ServerMsg::DownloadSegmentAck { toggle: t },
            ) => {
                if t != toggle {
                    return fail(self, AbortCode::Toggle);
                }
                if pos >= self.len {
                    self.phase = Phase::Idle;
                    SdoStep::Done
                } else {
                    self.next_download_segment(!toggle, pos)
                }
            }
            (
                Phase::UploadInit,
                ServerMsg::UploadInit {
                    index: i,
                    sub: s,
                    data,
                    len,
                    size,
                },
            ) if (i, s) == (index, sub) => {
                if len > 0 {
                    self.buf[..usize::from(len)].copy_from_slice(&data[..usize::from(len)]);
                    self.len = usize::from(len);
                    self.phase = Phase::Idle;
                    SdoStep::Done
                } else if size as usize > MAX_TRANSFER {
                    fail(self, AbortCode::OutOfMemory)
                } else {
                    self.phase = Phase::UploadSegments { toggle: false };
                    SdoStep::Send(ClientMsg::UploadSegment { toggle: false }.encode())
                }
            }
            (
                Phase::UploadSegments { toggle },
                ServerMsg::UploadSegment {
                    toggle: t,
                    data,
                    len,
                    last,
                },
            ) => {
                if t != toggle {
                    return fail(self, AbortCode::Toggle);
                }
                let n = usize::from(len);
                if self.len + n > MAX_TRANSFER {
                    return fail(self, AbortCode::OutOfMemory);
                }
                self.buf[self.len..self.len + n].copy_from_slice(&data[..n]);
                self.len += n;
                if last {
                    self.phase = Phase::Idle;
                    SdoStep::Done
                } else {
                    self.phase = Phase::UploadSegments { toggle: !toggle };
                    SdoStep::Send(ClientMsg::UploadSegment { toggle: !toggle }.encode())
                }
            }
            _ => fail(self, AbortCode::Command),
        }
    }

    fn next_download_segment(&mut self, toggle: bool, pos: usize) -> SdoStep {
        let n = (self.len - pos).min(7);
        let mut d = [0u8; 7];
        d[..n].copy_from_slice(&self.buf[pos..pos + n]);
        let last = pos + n >= self.len;
        self.phase = Phase::DownloadSegments {
            toggle,
            pos: pos + n,
        };
        SdoStep::Send(
            ClientMsg::DownloadSegment {
                toggle,
                data: d,
                len: n as u8,
                last,
            }
            .encode(),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::od::{Access, Entry, ObjectDictionary};
    use crate::sdo::SdoServer;

    fn od() -> ObjectDictionary<8> {
        let mut od = ObjectDictionary::new();
        od.insert(Entry::u16(0x6040, 0, Access::Rw, 0))
            .expect("room");
        od.insert(Entry::u32(0x1000, 0, Access::Const, 0x0002_0192))
            .expect("room");
        od.insert(Entry::string(0x1008, 0, Access::Rw, ""))
            .expect("room");
        od
    }

    /// Runs one transfer between a client and a server; the number of request frames sent.
    fn run(
        client: &mut SdoClient,
        server: &mut SdoServer,
        od: &mut ObjectDictionary<8>,
        first: [u8; 8],
    ) -> (SdoStep, usize) {
        let mut req = first;
        let mut frames = 1;
        loop {
            let Some(resp) = server.on_request(&req, od) else {
                return (SdoStep::Wait, frames);
            };
            match client.on_response(0, &resp) {
                SdoStep::Send(next) => {
                    req = next;
                    frames += 1;
                }
                other => return (other, frames),
            }
        }
    }

    #[test]
    fn expedited_both_ways() {
        let (mut c, mut s, mut od) = (SdoClient::new(1_000), SdoServer::new(), od());
        let first = c
            .download(0, 0x6040, 0, &0x0Fu16.to_le_bytes())
            .expect("idle");
        assert_eq!(run(&mut c, &mut s, &mut od, first), (SdoStep::Done, 1));
        assert_eq!(od.u32_at(0x6040, 0), 0x0F);
        let first = c.upload(0, 0x1000, 0).expect("idle");
        assert_eq!(run(&mut c, &mut s, &mut od, first), (SdoStep::Done, 1));
        assert_eq!(c.value(), &0x0002_0192u32.to_le_bytes());
    }

    #[test]
    fn segmented_of_several_segment_counts() {
        // 5 bytes: one segment; 7: one full; 8: two; 14: two full; 15: three; 48: seven.
        for n in [5usize, 7, 8, 14, 15, 30, 48] {
            let (mut c, mut s, mut od) = (SdoClient::new(1_000), SdoServer::new(), od());
            let text: heapless::Vec<u8, 48> = (0..n).map(|i| b'a' + (i % 26) as u8).collect();
            let first = c.download(0, 0x1008, 0, &text).expect("idle");
            let (step, frames) = run(&mut c, &mut s, &mut od, first);
            assert_eq!(
                (step, frames),
                (SdoStep::Done, 1 + n.div_ceil(7)),
                "download {n}"
            );
            assert_eq!(od.read(0x1008, 0).map(|e| e.value()), Ok(&text[..]));
            let first = c.upload(0, 0x1008, 0).expect("idle");
            let (step, frames) = run(&mut c, &mut s, &mut od, first);
            assert_eq!(
                (step, frames),
                (SdoStep::Done, 1 + n.div_ceil(7)),
                "upload {n}"
            );
            assert_eq!(c.value(), &text[..]);
        }
    }

    #[test]
    fn abort_paths() {
        let (mut c, mut s, mut od) = (SdoClient::new(1_000), SdoServer::new(), od());
        // The server refuses: no object, read-only, length; the client reports the code.
        let cases = [(
            c.download(0, 0x2000, 0, &[1]).expect("idle"),
            AbortCode::NoObject,
        )];
        for (first, code) in cases {
            let (step, _) = run(&mut c, &mut s, &mut od, first);
            assert!(
                matches!(step, SdoStep::Failed(SdoError::Abort { code: k, .. }, None) if k == code),
                "{step:?}"
            );
        }
        let first = c.download(0, 0x1000, 0, &[1, 2, 3, 4]).expect("idle");
        assert!(matches!(
            run(&mut c, &mut s, &mut od, first).0,
            SdoStep::Failed(
                SdoError::Abort {
                    code: AbortCode::ReadOnly,
                    ..
                },
                None
            )
        ));
        let first = c.download(0, 0x6040, 0, &[1, 2, 3]).expect("idle");
        assert!(matches!(
            run(&mut c, &mut s, &mut od, first).0,
            SdoStep::Failed(
                SdoError::Abort {
                    code: AbortCode::LengthTooHigh,
                    ..
                },
                None
            )
        ));
        let first = c.upload(0, 0x6040, 9).expect("idle");
        assert!(matches!(
            run(&mut c, &mut s, &mut od, first).0,
            SdoStep::Failed(
                SdoError::Abort {
                    code: AbortCode::NoSubIndex,
                    ..
                },
                None
            )
        ));

        // A wrong toggle from the client: the server aborts.
        let first = c.download(0, 0x1008, 0, b"0123456789").expect("idle");
        assert!(s.on_request(&first, &mut od).is_some());
        let bad = ClientMsg::DownloadSegment {
            toggle: true,
            data: [0; 7],
            len: 7,
            last: false,
        }
        .encode();
        let r = s.on_request(&bad, &mut od).expect("answers");
        assert_eq!(
            ServerMsg::decode(&r),
            Ok(ServerMsg::Abort {
                index: 0x1008,
                sub: 0,
                code: AbortCode::Toggle
            })
        );
        assert!(!s.busy());
        // A segment with no transfer under way, and garbage.
        let r = s.on_request(&bad, &mut od).expect("answers");
        assert!(matches!(
            ServerMsg::decode(&r),
            Ok(ServerMsg::Abort {
                code: AbortCode::Command,
                ..
            })
        ));
        let r = s.on_request(&[0xFF; 8], &mut od).expect("answers");
        assert!(matches!(
            ServerMsg::decode(&r),
            Ok(ServerMsg::Abort {
                code: AbortCode::Command,
                ..
            })
        ));

        // The client: busy, too long, a timeout that aborts, an unexpected answer.
        c.cancel();
        let _ = c.upload(10, 0x1000, 0).expect("idle");
        assert_eq!(c.upload(10, 0x1000, 0), Err(SdoError::Busy));
        assert_eq!(c.poll(1_010), SdoStep::Wait);
        let step = c.poll(1_011);
        assert!(
            matches!(step, SdoStep::Failed(SdoError::Timeout { index: 0x1000, sub: 0 }, Some(a))
            if ClientMsg::decode(&a) == Ok(ClientMsg::Abort { index: 0x1000, sub: 0, code: AbortCode::Timeout }))
        );
        assert_eq!(c.download(0, 1, 0, &[0; 49]), Err(SdoError::TooLong));
        let _ = c.upload(0, 0x1000, 0).expect("idle");
        let wrong = ServerMsg::DownloadAck {
            index: 0x1000,
            sub: 0,
        }
        .encode();
        assert!(matches!(
            c.on_response(0, &wrong),
            SdoStep::Failed(
                SdoError::Abort {
                    code: AbortCode::Command,
                    ..
                },
                Some(_)
            )
        ));
    }
}
