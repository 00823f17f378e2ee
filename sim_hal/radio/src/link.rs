//! Link state of the link (centre) adapter: EWMA-filtered RSS, loss after 1 s, hysteresis, roaming.
//!
//! Per sample, every AP's RSS at the link adapter goes through an EWMA (`alpha` per sample; an AP
//! not heard counts as the sensitivity floor). Connected: the link is lost when its AP's filtered
//! RSS stays below the threshold for `loss_time_s`, and it roams to another AP of the same network
//! that is `roam_margin_db` stronger. Disconnected: it joins the strongest AP of the network as
//! soon as that one's filtered RSS reaches the threshold plus the hysteresis.

use hal::Nanos;
use hal::clock::secs_to_nanos;
use hal::wifi::LinkState;

use crate::config::LinkConfig;

/// The link-state machine.
#[derive(Debug, Clone)]
pub struct LinkTracker {
    cfg: LinkConfig,
    loss_ns: Nanos,
    floor_dbm: f64,
    eligible: Vec<bool>,
    filtered: Vec<Option<f64>>,
    state: LinkState,
    ap: Option<usize>,
    below_since: Option<Nanos>,
}

impl LinkTracker {
    /// A tracker over APs whose network membership is `eligible`; silence counts as `floor_dbm`.
    pub fn new(cfg: &LinkConfig, eligible: Vec<bool>, floor_dbm: f64) -> Self {
        let n = eligible.len();
        Self {
            cfg: cfg.clone(),
            loss_ns: secs_to_nanos(cfg.loss_time_s),
            floor_dbm,
            eligible,
            filtered: vec![None; n],
            state: LinkState::Disconnected,
            ap: None,
            below_since: None,
        }
    }

    /// One sample: `heard[i]` is AP `i`'s RSS at the link adapter (`None`: not heard).
    pub fn step(&mut self, now: Nanos, heard: &[Option<f64>]) {
        for (f, h) in self.filtered.iter_mut().zip(heard) {
            let x = h.unwrap_or(self.floor_dbm);
            *f = Some(f.map_or(x, |v| v + self.cfg.filter_alpha * (x - v)));
        }
        let threshold = self.cfg.threshold_dbm;
        let join = threshold + self.cfg.regain_hysteresis_db;
        if let (LinkState::Connected, Some(a)) = (self.state, self.ap) {
            let fa = self.filtered_dbm(a).unwrap_or(self.floor_dbm);
            if fa < threshold {
                let since = *self.below_since.get_or_insert(now);
                if now.saturating_sub(since) >= self.loss_ns {
                    self.state = LinkState::Disconnected;
                    self.ap = None;
                    self.below_since = None;
                }
            } else {
                self.below_since = None;
            }
            if let (LinkState::Connected, Some((b, fb))) = (self.state, self.strongest())
                && b != a
                && fb >= fa + self.cfg.roam_margin_db
                && fb >= join
            {
                self.ap = Some(b);
                self.below_since = None;
            }
        }
        if self.state != LinkState::Connected {
            // Disconnected (or just lost): scan and join the strongest AP of the network.
            self.state = LinkState::Disconnected;
            self.ap = None;
            if let Some((b, fb)) = self.strongest()
                && fb >= join
            {
                self.state = LinkState::Connected;
                self.ap = Some(b);
                self.below_since = None;
            }
        }
    }

    fn strongest(&self) -> Option<(usize, f64)> {
        let mut best: Option<(usize, f64)> = None;
        for (i, f) in self.filtered.iter().enumerate() {
            if let (true, Some(v)) = (self.eligible[i], *f)
                && best.is_none_or(|(_, b)| v > b)
            {
                best = Some((i, v));
            }
        }
        best
    }

    /// Connected or not.
    pub fn state(&self) -> LinkState {
        self.state
    }

    /// The AP the link is associated with.
    pub fn ap(&self) -> Option<usize> {
        if self.state == LinkState::Connected {
            self.ap
        } else {
            None
        }
    }

    /// AP `i`'s filtered RSS at the link adapter, dBm.
    pub fn filtered_dbm(&self, i: usize) -> Option<f64> {
        self.filtered.get(i).copied().flatten()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: Nanos = 1_000_000;

    /// Feeds one AP at 5 Hz from `t0`, `n` samples of `rss`; returns the time after the last.
    fn feed(l: &mut LinkTracker, t0: Nanos, n: usize, rss: f64) -> Nanos {
        for k in 0..n {
            l.step(t0 + k as Nanos * 200 * MS, &[Some(rss)]);
        }
        t0 + n as Nanos * 200 * MS
    }

    #[test]
    fn loss_takes_one_second_below_threshold_and_regain_needs_the_hysteresis() {
        let cfg = LinkConfig {
            filter_alpha: 1.0,
            ..LinkConfig::default()
        };
        let mut l = LinkTracker::new(&cfg, vec![true], -95.0);
        let t = feed(&mut l, 0, 3, -70.0);
        assert_eq!((l.state(), l.ap()), (LinkState::Connected, Some(0)));
        // Below -85 dBm: still connected for the first second (samples at 0, 200, ..., 800 ms).
        let t = feed(&mut l, t, 5, -86.0);
        assert_eq!(l.state(), LinkState::Connected);
        let t = feed(&mut l, t, 1, -86.0);
        assert_eq!(
            l.state(),
            LinkState::Disconnected,
            "lost after 1 s below the threshold"
        );
        // Back above the threshold but inside the 3 dB hysteresis: stays disconnected.
        let t = feed(&mut l, t, 20, -83.0);
        assert_eq!(l.state(), LinkState::Disconnected);
        feed(&mut l, t, 1, -82.0);
        assert_eq!((l.state(), l.ap()), (LinkState::Connected, Some(0)));
    }

    #[test]
    fn a_short_dip_does_not_drop_the_link() {
        let cfg = LinkConfig {
            filter_alpha: 1.0,
            ..LinkConfig::default()
        };
        let mut l = LinkTracker::new(&cfg, vec![true], -95.0);
        let mut t = feed(&mut l, 0, 3, -70.0);
        for _ in 0..10 {
            t = feed(&mut l, t, 4, -90.0);
            t = feed(&mut l, t, 1, -80.0);
        }
        assert_eq!(l.state(), LinkState::Connected);
    }

    #[test]
    fn filter_smooths_a_single_deep_fade() {
        let mut l = LinkTracker::new(&LinkConfig::default(), vec![true], -95.0);
        let t = feed(&mut l, 0, 10, -80.0);
        feed(&mut l, t, 1, -120.0);
        let f = l.filtered_dbm(0).unwrap_or(f64::NAN);
        assert!(
            (f - (-80.0 + 0.3 * -40.0)).abs() < 1e-9,
            "EWMA with alpha 0.3: {f}"
        );
        assert_eq!(l.state(), LinkState::Connected);
    }

    #[test]
    fn roams_to_the_strongest_ap_of_its_network() {
        let cfg = LinkConfig {
            filter_alpha: 1.0,
            ..LinkConfig::default()
        };
        let mut l = LinkTracker::new(&cfg, vec![true, false, true], -95.0);
        l.step(0, &[Some(-60.0), Some(-40.0), Some(-70.0)]);
        assert_eq!(l.ap(), Some(0), "AP 1 is another network");
        l.step(200 * MS, &[Some(-60.0), Some(-40.0), Some(-55.0)]);
        assert_eq!(l.ap(), Some(0), "5 dB is inside the roaming margin");
        l.step(400 * MS, &[Some(-60.0), Some(-40.0), Some(-53.0)]);
        assert_eq!(l.ap(), Some(2));
        // AP 2 goes silent: AP 0 is now far stronger than its filtered RSS, so it roams at once.
        l.step(600 * MS, &[Some(-60.0), None, None]);
        assert_eq!((l.state(), l.ap()), (LinkState::Connected, Some(0)));
    }

    #[test]
    fn with_no_other_ap_a_silent_ap_is_lost_after_one_second() {
        let mut l = LinkTracker::new(&LinkConfig::default(), vec![true], -95.0);
        let t = feed(&mut l, 0, 10, -60.0);
        let mut k = 0;
        while l.state() == LinkState::Connected {
            l.step(t + k * 200 * MS, &[None]);
            k += 1;
        }
        // The EWMA needs a few samples to sink below -85 dBm, then 1 s more to drop.
        let below = (0..)
            .find(|&n| -95.0 + 35.0 * 0.7_f64.powi(n + 1) < -85.0)
            .unwrap_or(0) as u64;
        assert_eq!(
            k - 1,
            below + 5,
            "lost {} samples after going silent",
            k - 1
        );
        assert_eq!(l.ap(), None);
    }
}
