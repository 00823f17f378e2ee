//! Netlink and generic-netlink framing: message and attribute iterators over bytes, and a request
//! builder.
//!
//! Layouts (include/uapi/linux/netlink.h, genetlink.h), all in host byte order:
//!
//! - `nlmsghdr`: `u32 len` (header included), `u16 type`, `u16 flags`, `u32 seq`, `u32 pid`;
//!   messages are padded to 4 bytes (`NLMSG_ALIGN`).
//! - `genlmsghdr`: `u8 cmd`, `u8 version`, `u16 reserved`, after the `nlmsghdr`.
//! - `nlattr`: `u16 len` (header included, padding not), `u16 type` (top two bits are the
//!   nested and net-byte-order flags); attributes are padded to 4 bytes (`NLA_ALIGN`).
//! - `NLMSG_ERROR` carries an `i32` (0 for an acknowledgement, else minus the errno) and the
//!   request's header; `NLMSG_DONE` ends a dump.
//!
//! Everything here is a pure function over a byte slice, bounds-checked, so it can be tested on
//! fixtures and fuzzed: malformed input gives an error, never a panic or an endless loop.

/// `nlmsghdr` size.
pub const NLMSG_HDRLEN: usize = 16;
/// `genlmsghdr` size.
pub const GENL_HDRLEN: usize = 4;
/// `nlattr` header size.
pub const NLA_HDRLEN: usize = 4;

/// No-op message.
pub const NLMSG_NOOP: u16 = 1;
/// Error or acknowledgement.
pub const NLMSG_ERROR: u16 = 2;
/// End of a dump.
pub const NLMSG_DONE: u16 = 3;
/// Data lost.
pub const NLMSG_OVERRUN: u16 = 4;

/// A request.
pub const NLM_F_REQUEST: u16 = 0x1;
/// Part of a multi-part reply.
pub const NLM_F_MULTI: u16 = 0x2;
/// Ask for an acknowledgement.
pub const NLM_F_ACK: u16 = 0x4;
/// Dump every object (`NLM_F_ROOT | NLM_F_MATCH`).
pub const NLM_F_DUMP: u16 = 0x300;

/// The generic-netlink controller's family id.
pub const GENL_ID_CTRL: u16 = 0x10;
/// Controller: resolve a family.
pub const CTRL_CMD_GETFAMILY: u8 = 3;
/// Controller: family id attribute (`u16`).
pub const CTRL_ATTR_FAMILY_ID: u16 = 1;
/// Controller: family name attribute (NUL-terminated string).
pub const CTRL_ATTR_FAMILY_NAME: u16 = 2;

const NLA_TYPE_MASK: u16 = 0x3fff;

/// Rounds `n` up to the 4-byte netlink alignment.
pub const fn align(n: usize) -> usize {
    (n + 3) & !3
}

/// Why bytes are not valid netlink.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum NetlinkError {
    /// A header or payload runs past the end of the buffer.
    #[error("truncated netlink message")]
    Truncated,
    /// A length field is smaller than its header.
    #[error("netlink length field shorter than its header")]
    BadLength,
}

/// One netlink message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Message<'a> {
    /// `nlmsg_type`: a family id, or one of the `NLMSG_*` control types.
    pub ty: u16,
    /// `nlmsg_flags`.
    pub flags: u16,
    /// `nlmsg_seq`.
    pub seq: u32,
    /// `nlmsg_pid`.
    pub pid: u32,
    /// The bytes after the header, up to `nlmsg_len`.
    pub payload: &'a [u8],
}

fn u16_at(b: &[u8], at: usize) -> Option<u16> {
    let s = b.get(at..at.checked_add(2)?)?;
    Some(u16::from_ne_bytes([s[0], s[1]]))
}

fn u32_at(b: &[u8], at: usize) -> Option<u32> {
    let s = b.get(at..at.checked_add(4)?)?;
    Some(u32::from_ne_bytes([s[0], s[1], s[2], s[3]]))
}

/// The messages of one `recv` buffer, in order; stops after the first error.
pub fn messages(buf: &[u8]) -> Messages<'_> {
    Messages { rest: buf }
}

/// Iterator of [`messages`].
#[derive(Debug, Clone)]
pub struct Messages<'a> {
    rest: &'a [u8],
}

impl<'a> Iterator for Messages<'a> {
    type Item = Result<Message<'a>, NetlinkError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.rest.is_empty() {
            return None;
        }
        let b = self.rest;
        let Some(len) = u32_at(b, 0) else {
            self.rest = &[];
            return Some(Err(NetlinkError::Truncated));
        };
        let len = len as usize;
        let fail = |s: &mut Self, e| {
            s.rest = &[];
            Some(Err(e))
        };
        if len < NLMSG_HDRLEN {
            return fail(self, NetlinkError::BadLength);
        }
        if len > b.len() {
            return fail(self, NetlinkError::Truncated);
        }
        let (Some(ty), Some(flags), Some(seq), Some(pid)) =
            (u16_at(b, 4), u16_at(b, 6), u32_at(b, 8), u32_at(b, 12))
        else {
            return fail(self, NetlinkError::Truncated);
        };
        let payload = &b[NLMSG_HDRLEN..len];
        self.rest = b.get(align(len)..).unwrap_or(&[]);
        Some(Ok(Message {
            ty,
            flags,
            seq,
            pid,
            payload,
        }))
    }
}

/// One attribute.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Attr<'a> {
    /// The attribute type without the nested / byte-order flags.
    pub ty: u16,
    /// The value bytes (padding excluded).
    pub value: &'a [u8],
}

impl<'a> Attr<'a> {
    /// The value as a `u8`, when it has at least one byte.
    pub fn u8(&self) -> Option<u8> {
        self.value.first().copied()
    }

    /// The value as a host-order `u16`.
    pub fn u16(&self) -> Option<u16> {
        (self.value.len() >= 2)
            .then(|| u16_at(self.value, 0))
            .flatten()
    }

    /// The value as a host-order `u32`.
    pub fn u32(&self) -> Option<u32> {
        (self.value.len() >= 4)
            .then(|| u32_at(self.value, 0))
            .flatten()
    }

    /// The attributes nested in this one.
    pub fn nested(&self) -> Attrs<'a> {
        attrs(self.value)
    }
}

/// The attributes of `buf`, in order; stops after the first error.
pub fn attrs(buf: &[u8]) -> Attrs<'_> {
    Attrs { rest: buf }
}

/// Iterator of [`attrs`].
#[derive(Debug, Clone)]
pub struct Attrs<'a> {
    rest: &'a [u8],
}

impl<'a> Iterator for Attrs<'a> {
    type Item = Result<Attr<'a>, NetlinkError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.rest.is_empty() {
            return None;
        }
        let b = self.rest;
        self.rest = &[];
        let (Some(len), Some(ty)) = (u16_at(b, 0), u16_at(b, 2)) else {
            return Some(Err(NetlinkError::Truncated));
        };
        let len = len as usize;
        if len < NLA_HDRLEN {
            return Some(Err(NetlinkError::BadLength));
        }
        let Some(value) = b.get(NLA_HDRLEN..len) else {
            return Some(Err(NetlinkError::Truncated));
        };
        // The last attribute's padding may be missing from the buffer.
        self.rest = b.get(align(len)..).unwrap_or(&[]);
        Some(Ok(Attr {
            ty: ty & NLA_TYPE_MASK,
            value,
        }))
    }
}

/// The generic-netlink header and attributes of a message payload.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct GenlMessage<'a> {
    /// `genlmsghdr.cmd`.
    pub cmd: u8,
    /// `genlmsghdr.version`.
    pub version: u8,
    /// The attribute bytes.
    pub attrs: &'a [u8],
}

/// Splits a generic-netlink payload into header and attributes.
pub fn genl(payload: &[u8]) -> Result<GenlMessage<'_>, NetlinkError> {
    if payload.len() < GENL_HDRLEN {
        return Err(NetlinkError::Truncated);
    }
    Ok(GenlMessage {
        cmd: payload[0],
        version: payload[1],
        attrs: &payload[GENL_HDRLEN..],
    })
}

/// The error code of an `NLMSG_ERROR` payload: 0 for an acknowledgement, else a positive errno.
pub fn error_code(payload: &[u8]) -> Result<i32, NetlinkError> {
    let v = u32_at(payload, 0).ok_or(NetlinkError::Truncated)? as i32;
    Ok(v.checked_neg().unwrap_or(i32::MAX))
}

/// Writes one generic-netlink request into `out` (cleared first).
pub fn build_request(
    out: &mut Vec<u8>,
    family: u16,
    flags: u16,
    seq: u32,
    cmd: u8,
    version: u8,
    attrs: &[(u16, &[u8])],
) {
    out.clear();
    out.extend_from_slice(&[0; NLMSG_HDRLEN]);
    out.extend_from_slice(&[cmd, version, 0, 0]);
    for (ty, value) in attrs {
        let len = NLA_HDRLEN + value.len();
        out.extend_from_slice(&(len as u16).to_ne_bytes());
        out.extend_from_slice(&ty.to_ne_bytes());
        out.extend_from_slice(value);
        out.resize(align(out.len()), 0);
    }
    let total = out.len() as u32;
    out[0..4].copy_from_slice(&total.to_ne_bytes());
    out[4..6].copy_from_slice(&family.to_ne_bytes());
    out[6..8].copy_from_slice(&(flags | NLM_F_REQUEST).to_ne_bytes());
    out[8..12].copy_from_slice(&seq.to_ne_bytes());
    // pid 0: the kernel fills in the sender.
}

/// Where a reply stands after one `recv` buffer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Progress {
    /// The reply is complete.
    Done,
    /// More buffers belong to it (a dump not yet at `NLMSG_DONE`).
    More,
}

/// Why a reply is unusable.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum ReplyError {
    /// The bytes are not valid netlink.
    #[error(transparent)]
    Netlink(#[from] NetlinkError),
    /// The kernel answered with this errno.
    #[error("kernel error {0}")]
    Kernel(i32),
    /// The kernel dropped messages (`NLMSG_OVERRUN`).
    #[error("netlink overrun")]
    Overrun,
    /// A message is not what the request asks for.
    #[error("unexpected reply: {0}")]
    Unexpected(&'static str),
}

/// Walks the messages of one reply buffer that answer request `seq` (others are late answers to
/// earlier requests and are skipped), handing each data message to `on_data`.
///
/// Done at `NLMSG_DONE`, at an acknowledgement, or after a data message that is not part of a
/// multi-part reply; a non-zero `NLMSG_ERROR` (or a `NLMSG_DONE` carrying one) is
/// [`ReplyError::Kernel`].
pub fn walk_reply<'a>(
    buf: &'a [u8],
    seq: u32,
    mut on_data: impl FnMut(&Message<'a>) -> Result<(), ReplyError>,
) -> Result<Progress, ReplyError> {
    for m in messages(buf) {
        let m = m?;
        if m.seq != seq {
            continue;
        }
        match m.ty {
            NLMSG_NOOP => {}
            NLMSG_ERROR => {
                return match error_code(m.payload)? {
                    0 => Ok(Progress::Done),
                    e => Err(ReplyError::Kernel(e)),
                };
            }
            NLMSG_DONE => {
                // A dump may end with an error in NLMSG_DONE's payload (absent: success).
                return match error_code(m.payload) {
                    Ok(e) if e != 0 => Err(ReplyError::Kernel(e)),
                    _ => Ok(Progress::Done),
                };
            }
            NLMSG_OVERRUN => return Err(ReplyError::Overrun),
            _ => {
                on_data(&m)?;
                if m.flags & NLM_F_MULTI == 0 {
                    return Ok(Progress::Done);
                }
            }
        }
    }
    Ok(Progress::More)
}

/// The family id in a `CTRL_CMD_GETFAMILY` reply buffer; `Ok(None)` while the reply is incomplete.
pub fn parse_family_reply(buf: &[u8], seq: u32) -> Result<Option<u16>, ReplyError> {
    let mut id = None;
    let progress = walk_reply(buf, seq, |m| {
        if m.ty != GENL_ID_CTRL {
            return Err(ReplyError::Unexpected("not a controller message"));
        }
        for a in attrs(genl(m.payload)?.attrs) {
            let a = a?;
            if a.ty == CTRL_ATTR_FAMILY_ID {
                id = a.u16();
            }
        }
        Ok(())
    })?;
    match (progress, id) {
        (_, Some(id)) => Ok(Some(id)),
        (Progress::Done, None) => Err(ReplyError::Unexpected("family reply without an id")),
        (Progress::More, None) => Ok(None),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_built_request_parses_back() {
        let mut out = Vec::new();
        build_request(
            &mut out,
            GENL_ID_CTRL,
            0,
            7,
            CTRL_CMD_GETFAMILY,
            1,
            &[(CTRL_ATTR_FAMILY_NAME, b"nl80211\0")],
        );
        assert_eq!(out.len(), 16 + 4 + 12);
        let m: Vec<_> = messages(&out).collect();
        assert_eq!(m.len(), 1);
        let m = m[0].expect("valid");
        assert_eq!((m.ty, m.flags, m.seq), (GENL_ID_CTRL, NLM_F_REQUEST, 7));
        let g = genl(m.payload).expect("genl");
        assert_eq!(g.cmd, CTRL_CMD_GETFAMILY);
        let a: Vec<_> = attrs(g.attrs).map(|a| a.expect("attr")).collect();
        assert_eq!(
            a,
            vec![Attr {
                ty: CTRL_ATTR_FAMILY_NAME,
                value: b"nl80211\0"
            }]
        );
    }

    #[test]
    fn bad_lengths_end_iteration_with_an_error() {
        // len 8 < header.
        let mut b = [0u8; 16];
        b[0] = 8;
        assert_eq!(
            messages(&b).collect::<Vec<_>>(),
            vec![Err(NetlinkError::BadLength)]
        );
        // len 32 > buffer.
        b[0] = 32;
        assert_eq!(
            messages(&b).collect::<Vec<_>>(),
            vec![Err(NetlinkError::Truncated)]
        );
        // An attribute of length 2, and one that runs past the end.
        assert_eq!(
            attrs(&[2, 0, 1, 0]).collect::<Vec<_>>(),
            vec![Err(NetlinkError::BadLength)]
        );
        assert_eq!(
            attrs(&[9, 0, 1, 0, 1]).collect::<Vec<_>>(),
            vec![Err(NetlinkError::Truncated)]
        );
        assert_eq!(
            attrs(&[1]).collect::<Vec<_>>(),
            vec![Err(NetlinkError::Truncated)]
        );
        assert_eq!(error_code(&[0xfe, 0xff, 0xff, 0xff]), Ok(2));
        assert_eq!(error_code(&[0, 0, 0, 0x80]), Ok(i32::MAX));
    }

    #[test]
    fn replies_to_other_requests_are_skipped() {
        let mut out = Vec::new();
        build_request(&mut out, 0x1c, NLM_F_MULTI, 3, 1, 0, &[]);
        let mut seen = 0;
        assert_eq!(
            walk_reply(&out, 4, |_| {
                seen += 1;
                Ok(())
            }),
            Ok(Progress::More)
        );
        assert_eq!(seen, 0);
        assert_eq!(
            walk_reply(&out, 3, |_| {
                seen += 1;
                Ok(())
            }),
            Ok(Progress::More)
        );
        assert_eq!(seen, 1);
    }
}
