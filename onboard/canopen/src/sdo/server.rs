//! The SDO server of a node: answers one request frame with one response, expedited or
//! segmented, over anything that can be read and written by (index, sub-index).

use super::codec::{ClientMsg, ServerMsg};
use super::{AbortCode, MAX_TRANSFER};
use crate::od::ObjectDictionary;

/// What an SDO server reads and writes: an object dictionary, or a node that checks writes to
/// its communication objects before they reach the dictionary.
pub trait SdoTarget {
    /// Copies the value at (index, sub) into `out`; its length.
    fn sdo_read(
        &self,
        index: u16,
        sub: u8,
        out: &mut [u8; MAX_TRANSFER],
    ) -> Result<usize, AbortCode>;
    /// Writes `data` at (index, sub).
    fn sdo_write(&mut self, index: u16, sub: u8, data: &[u8]) -> Result<(), AbortCode>;
}

impl<const N: usize> SdoTarget for ObjectDictionary<N> {
    fn sdo_read(
        &self,
        index: u16,
        sub: u8,
        out: &mut [u8; MAX_TRANSFER],
    ) -> Result<usize, AbortCode> {
        let v = self.read(index, sub)?.value();
        out[..v.len()].copy_from_slice(v);
        Ok(v.len())
    }

    fn sdo_write(&mut self, index: u16, sub: u8, data: &[u8]) -> Result<(), AbortCode> {
        self.write(index, sub, data)
    }
}

#[derive(Debug, Clone)]
enum Transfer {
    Idle,
    Download {
        index: u16,
        sub: u8,
        toggle: bool,
        size: u32,
        buf: heapless::Vec<u8, MAX_TRANSFER>,
    },
    Upload {
        index: u16,
        sub: u8,
        toggle: bool,
        buf: [u8; MAX_TRANSFER],
        len: usize,
        pos: usize,
    },
}

/// One SDO server channel (the default SDO of a node, CiA 301 §7.2.4.2).
#[derive(Debug, Clone)]
pub struct SdoServer {
    transfer: Transfer,
}

impl Default for SdoServer {
    fn default() -> Self {
        Self::new()
    }
}

impl SdoServer {
    /// An idle server.
    pub const fn new() -> Self {
        Self {
            transfer: Transfer::Idle,
        }
    }

    /// True while a segmented transfer is under way.
    pub fn busy(&self) -> bool {
        !matches!(self.transfer, Transfer::Idle)
    }

    /// Answers one request (the data bytes of a frame to 0x600 + node); `None` when nothing is
    /// to be sent (an abort from the client).
    pub fn on_request(&mut self, data: &[u8], target: &mut impl SdoTarget) -> Option<[u8; 8]> {
        let msg = match ClientMsg::decode(data) {
            Ok(m) => m,
            Err(code) => return Some(self.abort(0, 0, code)),
        };
        let reply = match msg {
            ClientMsg::Abort { .. } => {
                self.transfer = Transfer::Idle;
                return None;
            }
            ClientMsg::InitiateDownload {
                index,
                sub,
                data,
                len,
                size,
            } => {
                if len > 0 {
                    match target.sdo_write(index, sub, &data[..usize::from(len)]) {
                        Ok(()) => {
                            self.transfer = Transfer::Idle;
                            ServerMsg::DownloadAck { index, sub }
                        }
                        Err(code) => return Some(self.abort(index, sub, code)),
                    }
                } else if size as usize > MAX_TRANSFER {
                    return Some(self.abort(index, sub, AbortCode::LengthTooHigh));
                } else {
                    self.transfer = Transfer::Download {
                        index,
                        sub,
                        toggle: false,
                        size,
                        buf: heapless::Vec::new(),
                    };
                    ServerMsg::DownloadAck { index, sub }
                }
            }
            ClientMsg::DownloadSegment {
                toggle,
                data,
                len,
                last,
            } => {
                let Transfer::Download {
                    index,
                    sub,
                    toggle: expected,
                    size,
                    buf,
                } = &mut self.transfer
                else {
                    return Some(self.abort(0, 0, AbortCode::Command));
                };
                let (index, sub, size) = (*index, *sub, *size);
                if toggle != *expected {
                    return Some(self.abort(index, sub, AbortCode::Toggle));
                }
                if buf.extend_from_slice(&data[..usize::from(len)]).is_err() {
                    return Some(self.abort(index, sub, AbortCode::LengthTooHigh));
                }
                *expected = !toggle;
                if last {
                    if size != 0 && buf.len() != size as usize {
                        return Some(self.abort(index, sub, AbortCode::LengthMismatch));
                    }
                    let mut bytes = [0u8; MAX_TRANSFER];
                    let n = buf.len();
                    bytes[..n].copy_from_slice(buf);
                    self.transfer = Transfer::Idle;
                    if let Err(code) = target.sdo_write(index, sub, &bytes[..n]) {
                        return Some(self.abort(index, sub, code));
                    }
                }
                ServerMsg::DownloadSegmentAck { toggle }
            }
            ClientMsg::InitiateUpload { index, sub } => {
                let mut buf = [0u8; MAX_TRANSFER];
                let len = match target.sdo_read(index, sub, &mut buf) {
                    Ok(n) => n,
                    Err(code) => return Some(self.abort(index, sub, code)),
                };
                if len <= 4 && len > 0 {
                    self.transfer = Transfer::Idle;
                    let mut d = [0u8; 4];
                    d[..len].copy_from_slice(&buf[..len]);
                    ServerMsg::UploadInit {
                        index,
                        sub,
                        data: d,
                        len: len as u8,
                        size: 0,
                    }
                } else {
                    self.transfer = Transfer::Upload {
                        index,
                        sub,
                        toggle: false,
                        buf,
                        len,
                        pos: 0,
                    };
                    ServerMsg::UploadInit {
                        index,
                        sub,
                        data: [0; 4],
                        len: 0,
                        size: len as u32,
                    }
                }
            }
            ClientMsg::UploadSegment { toggle } => {
                let Transfer::Upload {
                    index,
                    sub,
                    toggle: expected,
                    buf,
                    len,
                    pos,
                } = &mut self.transfer
                else {
                    return Some(self.abort(0, 0, AbortCode::Command));
                };
                if toggle != *expected {
                    let (i, s) = (*index, *sub);
                    return Some(self.abort(i, s, AbortCode::Toggle));
                }
                let n = (*len - *pos).min(7);
                let mut d = [0u8; 7];
                d[..n].copy_from_slice(&buf[*pos..*pos + n]);
                *pos += n;
                *expected = !toggle;
                let last = *pos >= *len;
                if last {
                    self.transfer = Transfer::Idle;
                }
                ServerMsg::UploadSegment {
                    toggle,
                    data: d,
                    len: n as u8,
                    last,
                }
            }
        };
        Some(reply.encode())
    }

    fn abort(&mut self, index: u16, sub: u8, code: AbortCode) -> [u8; 8] {
        self.transfer = Transfer::Idle;
        ServerMsg::Abort { index, sub, code }.encode()
    }
}
