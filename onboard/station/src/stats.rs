//! The station's figures: video rate, command outcomes, refused page requests and the DoA
//! colour bar's latency from the bridge to the page's redraw.

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use serde::Serialize;

/// Window of the video rate. Our choice: long enough to average a 15 Hz stream's jitter, short
/// enough to show a stall within seconds.
pub const VIDEO_WINDOW: Duration = Duration::from_secs(5);
/// DoA reports remembered for matching the page's `rendered` messages (a page answers within a
/// frame or two; 256 reports are tens of seconds at the DoA rate).
const DOA_REMEMBERED: usize = 256;
/// Latencies kept for the percentiles (the newest; older ones are dropped).
const LATENCIES_KEPT: usize = 100_000;

/// Percentiles of the DoA colour bar's latency, ms: from `bridge_rx_unix_ns` (the bridge's wall
/// clock when it took the report) to `rendered_unix_ns` (the page's, after the redraw).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct LatencyMs {
    /// Median, ms (0 without samples).
    pub p50: f64,
    /// 99th percentile, ms (0 without samples).
    pub p99: f64,
    /// Redraws measured.
    pub count: u64,
}

/// A copy of the station's figures, as `/stats` and the `--json` line give them.
#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct StatsSnapshot {
    /// Camera frames relayed per second over the last [`VIDEO_WINDOW`] (or since the first
    /// frame, when that is shorter).
    pub video_fps: f64,
    /// Camera frames relayed in all.
    pub video_frames: u64,
    /// Camera frames relayed per second of link-up time since the first frame: the stream's
    /// rate while it could flow (`video_fps` falls to 0 within its window after a link loss).
    pub video_fps_link_up: f64,
    /// Commands published to the robot.
    pub commands_accepted: u64,
    /// Commands dropped for exceeding the command rate.
    pub commands_dropped_rate: u64,
    /// Commands dropped while the link was lost.
    pub commands_dropped_link: u64,
    /// Commands refused as malformed (unknown mode, missing or non-finite values).
    pub commands_refused: u64,
    /// Page, WebSocket and stats requests refused for a wrong or missing token.
    pub refused_token: u64,
    /// DoA colour-bar latency.
    pub doa_latency_ms: LatencyMs,
    /// The station's view of the link.
    pub link_up: bool,
    /// Times the link was seen lost.
    pub link_losses: u64,
    /// Pages connected now.
    pub pages: u64,
}

/// The counters behind [`StatsSnapshot`].
#[derive(Debug, Default)]
pub struct Stats {
    frames: VecDeque<Instant>,
    first_frame: Option<Instant>,
    video_frames: u64,
    link_up: bool,
    /// Since when link-up time is being counted (the later of the link coming up and the first
    /// frame), while the link is up.
    up_since: Option<Instant>,
    /// Link-up time counted before `up_since`.
    up_total: Duration,
    /// Commands published.
    pub commands_accepted: u64,
    /// Commands over the rate.
    pub commands_dropped_rate: u64,
    /// Commands while the link was lost.
    pub commands_dropped_link: u64,
    /// Malformed commands.
    pub commands_refused: u64,
    /// Requests with a wrong or missing token.
    pub refused_token: u64,
    /// Times the link was lost.
    link_losses: u64,
    /// Pages connected.
    pub pages: u64,
    doa_bridge_rx: VecDeque<(u64, u64)>,
    latencies_ns: VecDeque<u64>,
}

impl Stats {
    /// A camera frame was relayed at `now`.
    pub fn video_frame(&mut self, now: Instant) {
        self.video_frames += 1;
        self.first_frame.get_or_insert(now);
        if self.link_up && self.up_since.is_none() {
            self.up_since = Some(now);
        }
        self.frames.push_back(now);
        self.forget_old_frames(now);
    }

    fn forget_old_frames(&mut self, now: Instant) {
        while self
            .frames
            .front()
            .is_some_and(|t| now.duration_since(*t) > VIDEO_WINDOW)
        {
            self.frames.pop_front();
        }
    }

    /// The station saw the link come up or go down at `now`.
    pub fn link_changed(&mut self, up: bool, now: Instant) {
        if up == self.link_up {
            return;
        }
        self.link_up = up;
        if up {
            if self.first_frame.is_some() {
                self.up_since = Some(now);
            }
        } else {
            self.link_losses += 1;
            if let Some(t) = self.up_since.take() {
                self.up_total += now.saturating_duration_since(t);
            }
        }
    }

    /// A DoA report `seq` went to the pages; the bridge took it at `bridge_rx_unix_ns`.
    pub fn doa_relayed(&mut self, seq: u64, bridge_rx_unix_ns: u64) {
        if self.doa_bridge_rx.len() == DOA_REMEMBERED {
            self.doa_bridge_rx.pop_front();
        }
        self.doa_bridge_rx.push_back((seq, bridge_rx_unix_ns));
    }

    /// A page redrew the colour bar for DoA report `seq` at `rendered_unix_ns`. Returns the
    /// latency, ns, or `None` when the report is unknown (too old, or never relayed) or the
    /// clocks put the redraw before the bridge's reception.
    pub fn doa_rendered(&mut self, seq: u64, rendered_unix_ns: u64) -> Option<u64> {
        let &(_, rx) = self.doa_bridge_rx.iter().rev().find(|(s, _)| *s == seq)?;
        let latency = rendered_unix_ns.checked_sub(rx)?;
        if self.latencies_ns.len() == LATENCIES_KEPT {
            self.latencies_ns.pop_front();
        }
        self.latencies_ns.push_back(latency);
        Some(latency)
    }

    /// The figures at `now`.
    pub fn snapshot(&mut self, now: Instant, link_up: bool) -> StatsSnapshot {
        self.forget_old_frames(now);
        let video_fps = match self.first_frame {
            Some(first) => {
                let span = now.duration_since(first).min(VIDEO_WINDOW).as_secs_f64();
                if span > 0.0 {
                    self.frames.len() as f64 / span
                } else {
                    0.0
                }
            }
            None => 0.0,
        };
        let up_time = self.up_total
            + self
                .up_since
                .map_or(Duration::ZERO, |t| now.saturating_duration_since(t));
        let video_fps_link_up = if up_time.is_zero() {
            0.0
        } else {
            self.video_frames as f64 / up_time.as_secs_f64()
        };
        let mut sorted: Vec<u64> = self.latencies_ns.iter().copied().collect();
        sorted.sort_unstable();
        StatsSnapshot {
            video_fps,
            video_frames: self.video_frames,
            video_fps_link_up,
            commands_accepted: self.commands_accepted,
            commands_dropped_rate: self.commands_dropped_rate,
            commands_dropped_link: self.commands_dropped_link,
            commands_refused: self.commands_refused,
            refused_token: self.refused_token,
            doa_latency_ms: LatencyMs {
                p50: percentile_ms(&sorted, 0.50),
                p99: percentile_ms(&sorted, 0.99),
                count: sorted.len() as u64,
            },
            link_up,
            link_losses: self.link_losses,
            pages: self.pages,
        }
    }
}

/// Nearest-rank percentile of sorted ns values, in ms.
fn percentile_ms(sorted: &[u64], q: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let rank = ((q * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len());
    sorted[rank - 1] as f64 / 1e6
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn video_rate_counts_the_frames_of_the_window() {
        let mut s = Stats::default();
        let t0 = Instant::now();
        // 15 Hz for 10 s: the window holds the last 5 s.
        for i in 0..150u64 {
            s.video_frame(t0 + Duration::from_millis(i * 1000 / 15));
        }
        let snap = s.snapshot(t0 + Duration::from_millis(149 * 1000 / 15), true);
        assert!((snap.video_fps - 15.0).abs() < 0.5, "{snap:?}");
        assert_eq!(snap.video_frames, 150);
    }

    #[test]
    fn the_link_up_rate_leaves_out_the_silence_after_a_loss() {
        let mut s = Stats::default();
        let t0 = Instant::now();
        let at = |ms: u64| t0 + Duration::from_millis(ms);
        s.link_changed(true, t0);
        // 15 Hz for 4 s from 1 s in; the link is lost at 5 s, seen at 5.5 s; silence to 10 s.
        for i in 0..60u64 {
            s.video_frame(at(1000 + i * 1000 / 15));
        }
        s.link_changed(false, at(5500));
        let snap = s.snapshot(at(10_000), false);
        assert_eq!(snap.link_losses, 1);
        assert_eq!(
            snap.video_fps, 0.0,
            "the window holds only silence: {snap:?}"
        );
        // 60 frames over the 4.5 s of link-up time after the first frame.
        assert!(
            (snap.video_fps_link_up - 60.0 / 4.5).abs() < 1e-6,
            "{snap:?}"
        );
        // Up again: the clock runs on from where it stopped.
        s.link_changed(true, at(11_000));
        for i in 0..15u64 {
            s.video_frame(at(11_000 + i * 1000 / 15));
        }
        let snap = s.snapshot(at(12_000), true);
        assert!(
            (snap.video_fps_link_up - 75.0 / 5.5).abs() < 1e-6,
            "{snap:?}"
        );
    }

    #[test]
    fn doa_latency_matches_reports_by_seq_and_skips_unknown_ones() {
        let mut s = Stats::default();
        for seq in 1..=100u64 {
            s.doa_relayed(seq, seq * 1_000_000_000);
        }
        for seq in 1..=100u64 {
            // seq ms of latency.
            assert_eq!(
                s.doa_rendered(seq, seq * 1_000_000_000 + seq * 1_000_000),
                Some(seq * 1_000_000)
            );
        }
        assert_eq!(s.doa_rendered(999, 5), None);
        assert_eq!(s.doa_rendered(1, 5), None, "before the bridge took it");
        let l = s.snapshot(Instant::now(), true).doa_latency_ms;
        assert_eq!((l.p50, l.p99, l.count), (50.0, 99.0, 100));
    }
}
