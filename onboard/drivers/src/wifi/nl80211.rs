//! nl80211 replies: what an interface is and which access point it is associated with, at what
//! signal.
//!
//! Two requests per interface and sample (include/uapi/linux/nl80211.h):
//!
//! - `NL80211_CMD_GET_INTERFACE` with `NL80211_ATTR_IFINDEX`: the reply (`NEW_INTERFACE`) says
//!   the interface type; only managed (station) interfaces have one associated AP.
//! - `NL80211_CMD_GET_STATION` as a dump with `NL80211_ATTR_IFINDEX`: on a managed interface the
//!   kernel lists the associated AP as its one station (`NEW_STATION`, `NL80211_ATTR_MAC` = the
//!   BSSID) with `NL80211_ATTR_STA_INFO` nested, holding `NL80211_STA_INFO_SIGNAL` (`u8` that is
//!   an `i8` dBm, the last received frame) and `NL80211_STA_INFO_SIGNAL_AVG`. No station: not
//!   associated.
//!
//! The station dump is used rather than `GET_SCAN`'s `NL80211_BSS_STATUS`: the scan table's
//! signal is as old as the last scan, the station's is per received frame, which is what the DoA
//! filters of annex C need.

use hal::wifi::Bssid;

use super::netlink::{Progress, ReplyError, attrs, genl, walk_reply};

/// The generic-netlink family name.
pub const FAMILY_NAME: &[u8] = b"nl80211\0";
/// `NL80211_CMD_GET_INTERFACE`.
pub const CMD_GET_INTERFACE: u8 = 5;
/// `NL80211_CMD_NEW_INTERFACE` (the reply to `GET_INTERFACE`).
pub const CMD_NEW_INTERFACE: u8 = 7;
/// `NL80211_CMD_GET_STATION`.
pub const CMD_GET_STATION: u8 = 17;
/// `NL80211_CMD_NEW_STATION` (the reply to `GET_STATION`).
pub const CMD_NEW_STATION: u8 = 19;
/// `NL80211_ATTR_IFINDEX` (`u32`).
pub const ATTR_IFINDEX: u16 = 3;
/// `NL80211_ATTR_IFNAME` (string).
pub const ATTR_IFNAME: u16 = 4;
/// `NL80211_ATTR_IFTYPE` (`u32`, `enum nl80211_iftype`).
pub const ATTR_IFTYPE: u16 = 5;
/// `NL80211_ATTR_MAC` (6 bytes).
pub const ATTR_MAC: u16 = 6;
/// `NL80211_ATTR_STA_INFO` (nested `enum nl80211_sta_info`).
pub const ATTR_STA_INFO: u16 = 21;
/// `NL80211_STA_INFO_SIGNAL` (`u8`, dBm as `i8`).
pub const STA_INFO_SIGNAL: u16 = 7;
/// `NL80211_STA_INFO_SIGNAL_AVG` (`u8`, dBm as `i8`).
pub const STA_INFO_SIGNAL_AVG: u16 = 13;
/// `NL80211_IFTYPE_STATION`.
pub const IFTYPE_STATION: u32 = 2;
/// `NL80211_IFTYPE_P2P_CLIENT` (a station too).
pub const IFTYPE_P2P_CLIENT: u32 = 8;

/// What `GET_INTERFACE` says.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct InterfaceInfo {
    /// `NL80211_ATTR_IFINDEX`.
    pub ifindex: Option<u32>,
    /// `NL80211_ATTR_IFTYPE`.
    pub iftype: Option<u32>,
    /// The interface's own address.
    pub mac: Option<Bssid>,
}

impl InterfaceInfo {
    /// Whether the interface is a station (managed or P2P client), the only kind with one AP.
    pub fn is_station(&self) -> bool {
        matches!(self.iftype, Some(IFTYPE_STATION | IFTYPE_P2P_CLIENT))
    }
}

/// One station of a `GET_STATION` dump.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Station {
    /// The peer's address: on a managed interface, the BSSID.
    pub mac: Bssid,
    /// Signal of the last received frame, dBm.
    pub signal_dbm: Option<i8>,
    /// Average signal, dBm.
    pub signal_avg_dbm: Option<i8>,
}

impl Station {
    /// The signal to report: the last frame's, else the average; 0 dBm counts as "none" (drivers
    /// that do not measure leave the field 0).
    pub fn best_signal_dbm(&self) -> Option<i8> {
        self.signal_dbm
            .filter(|&s| s != 0)
            .or(self.signal_avg_dbm.filter(|&s| s != 0))
    }
}

/// A station dump being read, buffer by buffer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct StationDump {
    /// The first station listed (the AP, on a managed interface).
    pub first: Option<Station>,
    /// How many stations were listed.
    pub count: usize,
}

fn mac(value: &[u8]) -> Option<Bssid> {
    let b: [u8; 6] = value.get(..6)?.try_into().ok()?;
    Some(Bssid(b))
}

/// Reads one buffer of the reply to `GET_INTERFACE` request `seq` from `family`.
pub fn parse_interface_reply(
    buf: &[u8],
    family: u16,
    seq: u32,
    out: &mut Option<InterfaceInfo>,
) -> Result<Progress, ReplyError> {
    walk_reply(buf, seq, |m| {
        if m.ty != family {
            return Err(ReplyError::Unexpected("not an nl80211 message"));
        }
        let g = genl(m.payload)?;
        if g.cmd != CMD_NEW_INTERFACE {
            return Err(ReplyError::Unexpected("not an interface message"));
        }
        let mut info = InterfaceInfo::default();
        for a in attrs(g.attrs) {
            let a = a?;
            match a.ty {
                ATTR_IFINDEX => info.ifindex = a.u32(),
                ATTR_IFTYPE => info.iftype = a.u32(),
                ATTR_MAC => info.mac = mac(a.value),
                _ => {}
            }
        }
        *out = Some(info);
        Ok(())
    })
}

/// Reads one buffer of the dump that answers `GET_STATION` request `seq` from `family`.
pub fn parse_station_reply(
    buf: &[u8],
    family: u16,
    seq: u32,
    dump: &mut StationDump,
) -> Result<Progress, ReplyError> {
    walk_reply(buf, seq, |m| {
        if m.ty != family {
            return Err(ReplyError::Unexpected("not an nl80211 message"));
        }
        let g = genl(m.payload)?;
        if g.cmd != CMD_NEW_STATION {
            return Err(ReplyError::Unexpected("not a station message"));
        }
        let mut peer = None;
        let (mut signal_dbm, mut signal_avg_dbm) = (None, None);
        for a in attrs(g.attrs) {
            let a = a?;
            match a.ty {
                ATTR_MAC => peer = mac(a.value),
                ATTR_STA_INFO => {
                    for s in a.nested() {
                        let s = s?;
                        match s.ty {
                            STA_INFO_SIGNAL => signal_dbm = s.u8().map(|v| v as i8),
                            STA_INFO_SIGNAL_AVG => signal_avg_dbm = s.u8().map(|v| v as i8),
                            _ => {}
                        }
                    }
                }
                _ => {}
            }
        }
        let Some(mac) = peer else {
            return Err(ReplyError::Unexpected("station without a MAC address"));
        };
        dump.count += 1;
        if dump.first.is_none() {
            dump.first = Some(Station {
                mac,
                signal_dbm,
                signal_avg_dbm,
            });
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wifi::netlink::{NLM_F_MULTI, build_request};

    const FAMILY: u16 = 0x1c;

    fn station_msg(seq: u32, mac: [u8; 6], signal: Option<i8>) -> Vec<u8> {
        let mut info = Vec::new();
        if let Some(s) = signal {
            info.extend_from_slice(&[5, 0, STA_INFO_SIGNAL as u8, 0, s as u8, 0, 0, 0]);
        }
        let mut out = Vec::new();
        build_request(
            &mut out,
            FAMILY,
            NLM_F_MULTI,
            seq,
            CMD_NEW_STATION,
            1,
            &[(ATTR_MAC, &mac), (ATTR_STA_INFO | 0x8000, &info)],
        );
        out
    }

    #[test]
    fn a_station_gives_its_mac_and_signal() {
        let mut buf = station_msg(9, [2, 0, 0, 0, 0, 1], Some(-61));
        let mut d = StationDump::default();
        assert_eq!(
            parse_station_reply(&buf, FAMILY, 9, &mut d),
            Ok(Progress::More)
        );
        // NLMSG_DONE, seq 9, payload 0.
        buf.extend_from_slice(&[20, 0, 0, 0, 3, 0, 2, 0, 9, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0]);
        let mut d = StationDump::default();
        assert_eq!(
            parse_station_reply(&buf, FAMILY, 9, &mut d),
            Ok(Progress::Done)
        );
        let s = d.first.expect("one station");
        assert_eq!(
            (s.mac, s.best_signal_dbm(), d.count),
            (Bssid([2, 0, 0, 0, 0, 1]), Some(-61), 1)
        );
    }

    #[test]
    fn zero_signal_means_none_and_average_is_the_fallback() {
        let s = Station {
            mac: Bssid([0; 6]),
            signal_dbm: Some(0),
            signal_avg_dbm: Some(-70),
        };
        assert_eq!(s.best_signal_dbm(), Some(-70));
        let s = Station {
            signal_avg_dbm: None,
            ..s
        };
        assert_eq!(s.best_signal_dbm(), None);
    }

    #[test]
    fn a_wrong_family_or_command_is_unexpected() {
        let buf = station_msg(1, [1; 6], Some(-50));
        let mut d = StationDump::default();
        assert!(matches!(
            parse_station_reply(&buf, FAMILY + 1, 1, &mut d),
            Err(ReplyError::Unexpected(_))
        ));
        let mut i = None;
        assert!(matches!(
            parse_interface_reply(&buf, FAMILY, 1, &mut i),
            Err(ReplyError::Unexpected(_))
        ));
    }
}
