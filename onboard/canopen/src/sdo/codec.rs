//! The eight data bytes of SDO messages (CiA 301 §7.2.4.3): the command specifier in bits 7-5
//! of byte 0, then index (LE), sub-index and up to four data bytes, or a segment of seven.

use super::AbortCode;

/// A message from the client (COB-ID 0x600 + node).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ClientMsg {
    /// Initiate download (ccs 1): expedited with `len` 1..=4 bytes in `data`, or segmented with
    /// the total `size` announced (`len` 0).
    InitiateDownload {
        /// Object index.
        index: u16,
        /// Sub-index.
        sub: u8,
        /// Expedited bytes (first `len`).
        data: [u8; 4],
        /// Expedited length; 0 for a segmented download.
        len: u8,
        /// Segmented: the announced size.
        size: u32,
    },
    /// Download segment (ccs 0).
    DownloadSegment {
        /// Toggle bit.
        toggle: bool,
        /// Segment bytes (first `len`).
        data: [u8; 7],
        /// 0..=7 bytes used.
        len: u8,
        /// No more segments.
        last: bool,
    },
    /// Initiate upload (ccs 2).
    InitiateUpload {
        /// Object index.
        index: u16,
        /// Sub-index.
        sub: u8,
    },
    /// Upload segment request (ccs 3).
    UploadSegment {
        /// Toggle bit.
        toggle: bool,
    },
    /// Abort transfer (cs 4).
    Abort {
        /// Object index.
        index: u16,
        /// Sub-index.
        sub: u8,
        /// Why.
        code: AbortCode,
    },
}

/// A message from the server (COB-ID 0x580 + node).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ServerMsg {
    /// Initiate download response (scs 3).
    DownloadAck {
        /// Object index.
        index: u16,
        /// Sub-index.
        sub: u8,
    },
    /// Download segment response (scs 1).
    DownloadSegmentAck {
        /// Toggle bit echoed.
        toggle: bool,
    },
    /// Initiate upload response (scs 2): expedited `len` 1..=4 bytes, or segmented with `size`.
    UploadInit {
        /// Object index.
        index: u16,
        /// Sub-index.
        sub: u8,
        /// Expedited bytes (first `len`).
        data: [u8; 4],
        /// Expedited length; 0 for a segmented upload.
        len: u8,
        /// Segmented: the size of the value.
        size: u32,
    },
    /// Upload segment response (scs 0).
    UploadSegment {
        /// Toggle bit.
        toggle: bool,
        /// Segment bytes (first `len`).
        data: [u8; 7],
        /// 0..=7 bytes used.
        len: u8,
        /// No more segments.
        last: bool,
    },
    /// Abort transfer (cs 4).
    Abort {
        /// Object index.
        index: u16,
        /// Sub-index.
        sub: u8,
        /// Why.
        code: AbortCode,
    },
}

fn header(cs: u8, index: u16, sub: u8) -> [u8; 8] {
    let i = index.to_le_bytes();
    [cs, i[0], i[1], sub, 0, 0, 0, 0]
}

fn mux(d: &[u8; 8]) -> (u16, u8) {
    (u16::from_le_bytes([d[1], d[2]]), d[3])
}

/// Byte 0 of an initiate with `len` expedited bytes or a segmented `size`, and bytes 4..8.
fn initiate(cs: u8, index: u16, sub: u8, data: &[u8; 4], len: u8, size: u32) -> [u8; 8] {
    let mut b = if len > 0 {
        let mut b = header(cs | 0x03 | ((4 - len.min(4)) << 2), index, sub);
        b[4..8].copy_from_slice(data);
        b
    } else {
        let mut b = header(cs | 0x01, index, sub);
        b[4..8].copy_from_slice(&size.to_le_bytes());
        b
    };
    if len > 0 {
        b[4 + usize::from(len.min(4))..].fill(0);
    }
    b
}

/// Decodes the `e`/`s`/`n` bits of an initiate: (expedited bytes, length, announced size).
fn initiate_payload(d: &[u8; 8]) -> ([u8; 4], u8, u32) {
    let (e, s) = (d[0] & 0x02 != 0, d[0] & 0x01 != 0);
    let mut data = [0u8; 4];
    data.copy_from_slice(&d[4..8]);
    match (e, s) {
        // Expedited with size: 4 - n bytes.
        (true, true) => (data, 4 - ((d[0] >> 2) & 0x03), 0),
        // Expedited, size unspecified: all four bytes (CiA 301 allows it).
        (true, false) => (data, 4, 0),
        (false, true) => ([0; 4], 0, u32::from_le_bytes(data)),
        (false, false) => ([0; 4], 0, 0),
    }
}

fn segment(cs: u8, toggle: bool, data: &[u8; 7], len: u8, last: bool) -> [u8; 8] {
    let len = len.min(7);
    let mut b = [0u8; 8];
    b[0] = cs | (u8::from(toggle) << 4) | ((7 - len) << 1) | u8::from(last);
    b[1..1 + usize::from(len)].copy_from_slice(&data[..usize::from(len)]);
    b
}

fn segment_payload(d: &[u8; 8]) -> (bool, [u8; 7], u8, bool) {
    let mut data = [0u8; 7];
    data.copy_from_slice(&d[1..8]);
    let len = 7 - ((d[0] >> 1) & 0x07);
    data[usize::from(len)..].fill(0);
    (d[0] & 0x10 != 0, data, len, d[0] & 0x01 != 0)
}

fn abort(index: u16, sub: u8, code: AbortCode) -> [u8; 8] {
    let mut b = header(0x80, index, sub);
    b[4..8].copy_from_slice(&code.code().to_le_bytes());
    b
}

fn abort_code(d: &[u8; 8]) -> AbortCode {
    AbortCode::from_code(u32::from_le_bytes([d[4], d[5], d[6], d[7]]))
}

/// SDO frames are always eight bytes (CiA 301 §7.2.4.3); shorter ones are refused.
fn eight(data: &[u8]) -> Option<&[u8; 8]> {
    data.get(..8)?.try_into().ok()
}

impl ClientMsg {
    /// The eight data bytes.
    pub fn encode(&self) -> [u8; 8] {
        match *self {
            Self::InitiateDownload {
                index,
                sub,
                data,
                len,
                size,
            } => initiate(0x20, index, sub, &data, len, size),
            Self::DownloadSegment {
                toggle,
                data,
                len,
                last,
            } => segment(0x00, toggle, &data, len, last),
            Self::InitiateUpload { index, sub } => header(0x40, index, sub),
            Self::UploadSegment { toggle } => [0x60 | (u8::from(toggle) << 4), 0, 0, 0, 0, 0, 0, 0],
            Self::Abort { index, sub, code } => abort(index, sub, code),
        }
    }

    /// Decodes a request; `Err` with the abort code a server answers to garbage.
    pub fn decode(data: &[u8]) -> Result<Self, AbortCode> {
        let d = eight(data).ok_or(AbortCode::Command)?;
        let (index, sub) = mux(d);
        Ok(match d[0] >> 5 {
            1 => {
                let (data, len, size) = initiate_payload(d);
                Self::InitiateDownload {
                    index,
                    sub,
                    data,
                    len,
                    size,
                }
            }
            0 => {
                let (toggle, data, len, last) = segment_payload(d);
                Self::DownloadSegment {
                    toggle,
                    data,
                    len,
                    last,
                }
            }
            2 => Self::InitiateUpload { index, sub },
            3 => Self::UploadSegment {
                toggle: d[0] & 0x10 != 0,
            },
            4 => Self::Abort {
                index,
                sub,
                code: abort_code(d),
            },
            _ => return Err(AbortCode::Command),
        })
    }
}

impl ServerMsg {
    /// The eight data bytes.
    pub fn encode(&self) -> [u8; 8] {
        match *self {
            Self::DownloadAck { index, sub } => header(0x60, index, sub),
            Self::DownloadSegmentAck { toggle } => {
                [0x20 | (u8::from(toggle) << 4), 0, 0, 0, 0, 0, 0, 0]
            }
            Self::UploadInit {
                index,
                sub,
                data,
                len,
                size,
            } => initiate(0x40, index, sub, &data, len, size),
            Self::UploadSegment {
                toggle,
                data,
                len,
                last,
            } => segment(0x00, toggle, &data, len, last),
            Self::Abort { index, sub, code } => abort(index, sub, code),
        }
    }

    /// Decodes a response; `Err` for bytes that are no server message.
    pub fn decode(data: &[u8]) -> Result<Self, AbortCode> {
        let d = eight(data).ok_or(AbortCode::Command)?;
        let (index, sub) = mux(d);
        Ok(match d[0] >> 5 {
            3 => Self::DownloadAck { index, sub },
            1 => Self::DownloadSegmentAck {
                toggle: d[0] & 0x10 != 0,
            },
            2 => {
                let (data, len, size) = initiate_payload(d);
                Self::UploadInit {
                    index,
                    sub,
                    data,
                    len,
                    size,
                }
            }
            0 => {
                let (toggle, data, len, last) = segment_payload(d);
                Self::UploadSegment {
                    toggle,
                    data,
                    len,
                    last,
                }
            }
            4 => Self::Abort {
                index,
                sub,
                code: abort_code(d),
            },
            _ => return Err(AbortCode::Command),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_bytes_and_round_trips() {
        // Expedited download of a u16 (2 bytes, n = 2): 0x2B (CiA 301 example).
        let m = ClientMsg::InitiateDownload {
            index: 0x6040,
            sub: 0,
            data: [0x0F, 0, 0, 0],
            len: 2,
            size: 0,
        };
        assert_eq!(m.encode(), [0x2B, 0x40, 0x60, 0, 0x0F, 0, 0, 0]);
        // A u32 is 0x23, a u8 0x2F; an upload request 0x40; its response for a u32 0x43.
        let u32_dl = ClientMsg::InitiateDownload {
            index: 0x1017,
            sub: 0,
            data: [1, 2, 3, 4],
            len: 4,
            size: 0,
        };
        assert_eq!(u32_dl.encode()[0], 0x23);
        assert_eq!(
            ClientMsg::InitiateUpload {
                index: 0x1000,
                sub: 0
            }
            .encode()[0],
            0x40
        );
        let up = ServerMsg::UploadInit {
            index: 0x1000,
            sub: 0,
            data: [0x92, 1, 2, 0],
            len: 4,
            size: 0,
        };
        assert_eq!(up.encode()[0], 0x43);
        let msgs_c = [
            m,
            u32_dl,
            ClientMsg::InitiateDownload {
                index: 1,
                sub: 2,
                data: [0; 4],
                len: 0,
                size: 40,
            },
            ClientMsg::DownloadSegment {
                toggle: true,
                data: [1, 2, 3, 0, 0, 0, 0],
                len: 3,
                last: true,
            },
            ClientMsg::InitiateUpload {
                index: 0x1008,
                sub: 0,
            },
            ClientMsg::UploadSegment { toggle: true },
            ClientMsg::Abort {
                index: 0x1008,
                sub: 0,
                code: AbortCode::Timeout,
            },
        ];
        for m in msgs_c {
            assert_eq!(ClientMsg::decode(&m.encode()), Ok(m), "{m:?}");
        }
        let msgs_s = [
            up,
            ServerMsg::DownloadAck {
                index: 0x6040,
                sub: 0,
            },
            ServerMsg::DownloadSegmentAck { toggle: true },
            ServerMsg::UploadInit {
                index: 0x1008,
                sub: 0,
                data: [0; 4],
                len: 0,
                size: 20,
            },
            ServerMsg::UploadSegment {
                toggle: false,
                data: [9; 7],
                len: 7,
                last: false,
            },
            ServerMsg::Abort {
                index: 0x2000,
                sub: 1,
                code: AbortCode::NoObject,
            },
        ];
        for m in msgs_s {
            assert_eq!(ServerMsg::decode(&m.encode()), Ok(m), "{m:?}");
        }
        assert_eq!(
            ServerMsg::Abort {
                index: 0x2000,
                sub: 1,
                code: AbortCode::NoObject
            }
            .encode(),
            [0x80, 0x00, 0x20, 0x01, 0x00, 0x00, 0x02, 0x06]
        );
        assert_eq!(ClientMsg::decode(&[0xE0; 8]), Err(AbortCode::Command));
        assert_eq!(ClientMsg::decode(&[0x40; 7]), Err(AbortCode::Command));
    }
}
