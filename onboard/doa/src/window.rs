//! The ring buffer of recent (position, boresight, adapter, RSS) samples that the world fit uses.
//!
//! A robot that stands still keeps seeing the same fading, so repeated samples of one adapter at
//! (nearly) the same place and heading are averaged into one entry instead of crowding out the
//! travelled part of the window; the entry's RSS is their running mean (the stored, filtered RSS).

use hal::Nanos;

/// Entries the window holds. Our choice: 512, about 100 sample epochs of five adapters, which
/// covers the default 1.5 m window at the 3 cm merge spacing.
pub const WINDOW_CAPACITY: usize = 512;

/// Repeated samples merged into one entry at most; later ones replace the oldest share, so an
/// entry still follows slow changes. Our choice: 16 (about 3 s at 5 Hz).
const MAX_MERGED: u16 = 16;

/// One stored sample, positions in the odometry frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitSample {
    /// Adapter position, odometry frame, m.
    pub x_m: f64,
    /// Adapter position, odometry frame, m.
    pub y_m: f64,
    /// Antenna boresight, odometry frame, rad.
    pub boresight_rad: f64,
    /// RSS, dBm (mean of the merged samples).
    pub rss_dbm: f64,
    /// The robot centre's path length when the sample was taken, m.
    pub travel_m: f64,
    /// The path the adapters had swept (centre path plus corner arcs) when it was taken, m.
    pub sweep_m: f64,
    /// Stamp of the newest merged sample, ns.
    pub stamp_ns: Nanos,
    /// Which adapter (index into the config's adapters).
    pub adapter: u8,
    /// True when the adapter heard nothing: the RSS was below `rss_dbm` (its sensitivity).
    pub censored: bool,
    /// How many samples are merged into this one.
    pub merged: u16,
}

const EMPTY: FitSample = FitSample {
    x_m: 0.0,
    y_m: 0.0,
    boresight_rad: 0.0,
    rss_dbm: 0.0,
    travel_m: 0.0,
    sweep_m: 0.0,
    stamp_ns: 0,
    adapter: 0,
    censored: false,
    merged: 0,
};

/// A fixed-capacity ring of [`FitSample`]s, oldest overwritten first.
#[derive(Debug, Clone)]
pub struct SampleWindow {
    buf: [FitSample; WINDOW_CAPACITY],
    /// Sequence number of the next entry; entry `s` lives at `s % WINDOW_CAPACITY`.
    next: u64,
    /// Sequence number of each adapter's newest entry.
    newest_of: [Option<u64>; hal::wifi::MAX_ADAPTERS],
}

impl Default for SampleWindow {
    fn default() -> Self {
        Self {
            buf: [EMPTY; WINDOW_CAPACITY],
            next: 0,
            newest_of: [None; hal::wifi::MAX_ADAPTERS],
        }
    }
}

impl SampleWindow {
    /// Stores `s`, or merges it into its adapter's newest entry when that one is closer than
    /// `spacing_m` and turned less than `rotation_rad`.
    pub fn push(&mut self, s: FitSample, spacing_m: f64, rotation_rad: f64) {
        let a = usize::from(s.adapter);
        if let Some(seq) = self.newest_of.get(a).copied().flatten() {
            let live = self.next - seq <= WINDOW_CAPACITY as u64;
            let e = &mut self.buf[(seq % WINDOW_CAPACITY as u64) as usize];
            let near = s.censored == e.censored
                && libm::hypot(s.x_m - e.x_m, s.y_m - e.y_m) < spacing_m
                && crate::angle::angle_between(s.boresight_rad, e.boresight_rad) < rotation_rad;
            if live && near {
                let n = f64::from(e.merged);
                e.rss_dbm = (e.rss_dbm * n + s.rss_dbm) / (n + 1.0);
                e.merged = (e.merged + 1).min(MAX_MERGED);
                e.stamp_ns = s.stamp_ns;
                return;
            }
        }
        let seq = self.next;
        self.buf[(seq % WINDOW_CAPACITY as u64) as usize] = FitSample { merged: 1, ..s };
        if let Some(slot) = self.newest_of.get_mut(a) {
            *slot = Some(seq);
        }
        self.next += 1;
    }

    /// The entries held, oldest first.
    pub fn iter(&self) -> impl Iterator<Item = &FitSample> + '_ {
        let len = self.len() as u64;
        (self.next - len..self.next).map(move |s| &self.buf[(s % WINDOW_CAPACITY as u64) as usize])
    }

    /// How many entries are held.
    pub fn len(&self) -> usize {
        (self.next.min(WINDOW_CAPACITY as u64)) as usize
    }

    /// True when no entry is held.
    pub fn is_empty(&self) -> bool {
        self.next == 0
    }

    /// Forgets every entry.
    pub fn clear(&mut self) {
        self.next = 0;
        self.newest_of = [None; hal::wifi::MAX_ADAPTERS];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(x: f64, rss: f64) -> FitSample {
        FitSample {
            x_m: x,
            rss_dbm: rss,
            adapter: 1,
            ..EMPTY
        }
    }

    #[test]
    fn merges_stationary_samples_and_wraps() {
        let mut w = SampleWindow::default();
        w.push(at(0.0, -60.0), 0.03, 0.1);
        w.push(at(0.01, -50.0), 0.03, 0.1);
        assert_eq!(w.len(), 1);
        let e = w.iter().next().copied().expect("one entry");
        assert_eq!((e.rss_dbm, e.merged), (-55.0, 2));
        for i in 0..(WINDOW_CAPACITY + 10) {
            w.push(at(0.1 * (i + 1) as f64, -70.0), 0.03, 0.1);
        }
        assert_eq!(w.len(), WINDOW_CAPACITY);
        let first = w.iter().next().copied().expect("entries");
        assert!(
            (first.x_m - 0.1 * 11.0).abs() < 1e-9,
            "oldest kept is the 11th push: {}",
            first.x_m
        );
        w.clear();
        assert!(w.is_empty() && w.iter().next().is_none());
    }
}
