//! The front end: takes each adapter's new, plausible samples of one common AP and filters them.
//!
//! Every adapter's RSS goes through the EWMA of annex C eq. 1 and then the moving average of
//! §3.2, whose window follows the 10 lambda rule of footnote 3. All adapters must refer to the
//! same access point: the link (centre) adapter's BSSID is the reference, and when it changes
//! (roaming, a new AP) every filter restarts, since the old values describe another field.

use hal::wifi::{AdapterPlacement, Bssid, MAX_ADAPTERS, WifiReadings};
use hal::{Nanos, Status};

use crate::config::DoaConfig;
use crate::ewma::Ewma;
use crate::maf::{MAF_CAPACITY, MovingAverage, window_samples};

/// RSS outside [`RSS_MIN_DBM`, `RSS_MAX_DBM`] is taken for a driver glitch and dropped.
///
/// Our choice: no 802.11 receiver decodes below -130 dBm, and +10 dBm is beyond any receiver's
/// input limit at robot distances.
pub const RSS_MIN_DBM: f64 = -130.0;
/// Upper plausibility limit, see [`RSS_MIN_DBM`].
pub const RSS_MAX_DBM: f64 = 10.0;

#[derive(Debug, Clone, Copy)]
struct Channel {
    last_stamp: Option<Nanos>,
    last_unheard: Option<Nanos>,
    ewma: Ewma,
    maf: MovingAverage<MAF_CAPACITY>,
    samples: u32,
}

/// What one cycle brought in.
#[derive(Debug, Clone, Copy)]
pub struct Ingested {
    /// Each adapter's new raw sample this cycle, dBm; NaN where there is none.
    pub raw: [f64; MAX_ADAPTERS],
    /// Adapters that reported hearing nothing (`Failed(Timeout)`) in an epoch the others sampled.
    pub censored: [bool; MAX_ADAPTERS],
    /// True when at least one adapter gave a new sample.
    pub any: bool,
    /// True when the reference access point changed and the filters restarted.
    pub ap_changed: bool,
}

/// Per-adapter filters and the choice of the common access point.
#[derive(Debug, Clone)]
pub struct FrontEnd {
    ch: [Channel; MAX_ADAPTERS],
    n: usize,
    link: Option<usize>,
    bssid: Option<Bssid>,
    newest_ns: Option<Nanos>,
    window: usize,
    rate_hz: f64,
    wavelength_m: f64,
    wavelengths: f64,
    max_age_ns: Nanos,
    min_samples: u32,
    alpha: f64,
}

impl FrontEnd {
    /// A front end for the adapters of `cfg` (assumed validated).
    pub fn new(cfg: &DoaConfig) -> Self {
        let ch = Channel {
            last_stamp: None,
            last_unheard: None,
            ewma: Ewma::new(cfg.ewma_alpha),
            maf: MovingAverage::default(),
            samples: 0,
        };
        Self {
            ch: [ch; MAX_ADAPTERS],
            n: cfg.adapters.len().min(MAX_ADAPTERS),
            link: cfg
                .adapters
                .iter()
                .position(|a| a.placement == AdapterPlacement::Centre),
            bssid: None,
            newest_ns: None,
            window: MAF_CAPACITY,
            rate_hz: cfg.sample_rate_hz,
            wavelength_m: cfg.wavelength_m,
            wavelengths: cfg.maf_wavelengths,
            max_age_ns: hal::clock::secs_to_nanos(cfg.max_input_age_s),
            min_samples: u32::from(cfg.min_samples),
            alpha: cfg.ewma_alpha,
        }
    }

    /// Restarts every filter and forgets the access point.
    pub fn reset(&mut self) {
        self.restart_filters();
        self.bssid = None;
    }

    fn restart_filters(&mut self) {
        for c in &mut self.ch {
            c.last_stamp = None;
            c.last_unheard = None;
            c.ewma.reset();
            c.maf.clear();
            c.samples = 0;
        }
        self.newest_ns = None;
    }

    /// Takes this cycle's readings; `speed_mps` sets the moving-average window (footnote 3).
    pub fn ingest(&mut self, speed_mps: f64, readings: &WifiReadings) -> Ingested {
        let mut out = Ingested {
            raw: [f64::NAN; MAX_ADAPTERS],
            censored: [false; MAX_ADAPTERS],
            any: false,
            ap_changed: false,
        };
        self.window = window_samples(
            speed_mps,
            self.rate_hz,
            self.wavelength_m,
            self.wavelengths,
            MAF_CAPACITY,
        );
        let slice = readings.as_slice();
        let n = self.n.min(slice.len());
        let plausible = |i: usize| {
            let r = &slice[i];
            let v = f64::from(r.value.rss_dbm);
            r.status == Status::Fresh && (RSS_MIN_DBM..=RSS_MAX_DBM).contains(&v)
        };
        // The link adapter names the AP; without it, keep the last one, or take the first heard.
        let candidate = match self.link {
            Some(l) if l < n && plausible(l) => Some(slice[l].value.bssid),
            _ => self
                .bssid
                .or_else(|| (0..n).find(|&i| plausible(i)).map(|i| slice[i].value.bssid)),
        };
        if candidate.is_some() && candidate != self.bssid {
            if self.bssid.is_some() {
                self.restart_filters();
                out.ap_changed = true;
            }
            self.bssid = candidate;
        }
        for (i, r) in slice.iter().enumerate().take(n) {
            if !plausible(i)
                || Some(r.value.bssid) != self.bssid
                || self.ch[i].last_stamp == Some(r.stamp_ns)
            {
                continue;
            }
            let v = f64::from(r.value.rss_dbm);
            let c = &mut self.ch[i];
            c.last_stamp = Some(r.stamp_ns);
            let f = c.ewma.update(v); // annex C eq. 1
            c.maf.push(f);
            c.samples = c.samples.saturating_add(1);
            out.raw[i] = v;
            out.any = true;
            self.newest_ns = Some(self.newest_ns.map_or(r.stamp_ns, |t| t.max(r.stamp_ns)));
        }
        if out.any {
            let pairs = slice
                .iter()
                .zip(self.ch.iter_mut())
                .zip(out.censored.iter_mut());
            for ((r, c), censored) in pairs.take(n) {
                if r.status == Status::Failed(hal::ErrorKind::Timeout)
                    && c.last_unheard != Some(r.stamp_ns)
                {
                    c.last_unheard = Some(r.stamp_ns);
                    *censored = true;
                }
            }
        }
        out
    }

    /// True when adapter `i` gave a sample within the freshness limit.
    pub fn is_current(&self, i: usize, now: Nanos) -> bool {
        i < self.n
            && self.ch[i]
                .last_stamp
                .is_some_and(|t| now.saturating_sub(t) <= self.max_age_ns)
    }

    /// True when adapter `i` is current and has at least `min_samples` samples since the restart.
    pub fn is_ready(&self, i: usize, now: Nanos) -> bool {
        self.is_current(i, now) && self.ch[i].samples >= self.min_samples
    }

    /// Samples adapter `i` has taken since the filters restarted.
    pub fn samples(&self, i: usize) -> u32 {
        if i < self.n { self.ch[i].samples } else { 0 }
    }

    /// Adapter `i`'s filtered RSS (EWMA, then moving average) and the variance of that mean, if current.
    pub fn filtered(&self, i: usize, now: Nanos) -> Option<(f64, f64)> {
        if !self.is_current(i, now) {
            return None;
        }
        let (mean, var) = self.ch[i].maf.mean_var(self.window)?;
        let k = self.window.min(self.ch[i].maf.len()) as f64;
        // EWMA output is correlated from sample to sample: about k alpha / (2 - alpha) independent values.
        let independent = (k * self.alpha / (2.0 - self.alpha)).max(1.0);
        Some((mean, var / independent))
    }

    /// The EWMA value of adapter `i` (no moving average), if current.
    pub fn ewma(&self, i: usize, now: Nanos) -> Option<f64> {
        if self.is_current(i, now) {
            self.ch[i].ewma.value()
        } else {
            None
        }
    }

    /// The moving-average window in use, samples.
    pub fn window(&self) -> usize {
        self.window
    }

    /// The access point the values refer to.
    pub fn bssid(&self) -> Option<Bssid> {
        self.bssid
    }

    /// Stamp of the newest sample taken since the filters restarted.
    pub fn newest_stamp(&self) -> Option<Nanos> {
        self.newest_ns
    }

    /// True when the newest sample is within the freshness limit.
    pub fn has_current_input(&self, now: Nanos) -> bool {
        self.newest_ns
            .is_some_and(|t| now.saturating_sub(t) <= self.max_age_ns)
    }
}
