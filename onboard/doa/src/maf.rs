//! Moving-average filter against spatial multipath fading, window by the ~10 lambda rule (annex C footnote 3).

/// The most samples a moving-average window holds.
///
/// Our choice: 64 samples cover 10 lambda (1.25 m) down to 0.1 m/s at 5 Hz; slower motion keeps
/// the last 64 samples (the robot has not gone anywhere new).
pub const MAF_CAPACITY: usize = 64;

/// The window, in samples, that spans `wavelengths` wavelengths of travel (annex C footnote 3).
///
/// `n = wavelengths * wavelength / speed * rate`: 0.2 m/s, 5 Hz and 10 x 0.125 m give 31 samples
/// (the footnote's "about 30"). Clamped to [1, `capacity`]; a non-finite or non-positive speed
/// gives `capacity`.
pub fn window_samples(
    speed_mps: f64,
    rate_hz: f64,
    wavelength_m: f64,
    wavelengths: f64,
    capacity: usize,
) -> usize {
    let span_m = wavelengths * wavelength_m;
    let speed = libm::fabs(speed_mps);
    if !(speed.is_finite() && speed > 0.0 && rate_hz.is_finite() && span_m.is_finite()) {
        return capacity.max(1);
    }
    let n = libm::round(span_m / speed * rate_hz);
    if n.is_nan() || n >= capacity as f64 {
        capacity.max(1)
    } else if n < 1.0 {
        1
    } else {
        n as usize
    }
}

/// A fixed-capacity history whose mean over the last `n` samples is the filter output.
#[derive(Debug, Clone, Copy)]
pub struct MovingAverage<const N: usize> {
    buf: [f64; N],
    head: usize,
    len: usize,
}

impl<const N: usize> Default for MovingAverage<N> {
    fn default() -> Self {
        Self {
            buf: [0.0; N],
            head: 0,
            len: 0,
        }
    }
}

impl<const N: usize> MovingAverage<N> {
    /// Appends a sample, dropping the oldest when full; a non-finite sample is ignored.
    pub fn push(&mut self, x: f64) {
        if !x.is_finite() || N == 0 {
            return;
        }
        self.buf[self.head] = x;
        self.head = (self.head + 1) % N;
        self.len = (self.len + 1).min(N);
    }

    /// How many samples are held.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True when no sample is held.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Mean and sample variance of the last `n` samples (fewer when fewer are held); `None` if empty.
    pub fn mean_var(&self, n: usize) -> Option<(f64, f64)> {
        let k = n.min(self.len);
        if k == 0 {
            return None;
        }
        let mut sum = 0.0;
        let mut sum2 = 0.0;
        for i in 0..k {
            let x = self.buf[(self.head + N - 1 - i) % N];
            sum += x;
            sum2 += x * x;
        }
        let mean = sum / k as f64;
        let var = if k > 1 {
            ((sum2 - sum * mean) / (k - 1) as f64).max(0.0)
        } else {
            0.0
        };
        Some((mean, var))
    }

    /// Forgets the history.
    pub fn clear(&mut self) {
        self.head = 0;
        self.len = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn footnote_3_example_gives_about_30() {
        assert_eq!(window_samples(0.2, 5.0, 0.125, 10.0, 64), 31);
        assert_eq!(window_samples(-0.2, 5.0, 0.125, 10.0, 64), 31);
        assert_eq!(window_samples(0.0, 5.0, 0.125, 10.0, 64), 64);
        assert_eq!(window_samples(f64::NAN, 5.0, 0.125, 10.0, 64), 64);
        assert_eq!(window_samples(100.0, 5.0, 0.125, 10.0, 64), 1);
    }

    #[test]
    fn averages_the_last_n() {
        let mut m = MovingAverage::<4>::default();
        assert_eq!(m.mean_var(3), None);
        for x in [1.0, 2.0, 3.0, 4.0, 5.0, f64::INFINITY] {
            m.push(x);
        }
        assert_eq!(m.len(), 4);
        let (mean, var) = m.mean_var(2).unwrap_or((0.0, 0.0));
        assert_eq!(mean, 4.5);
        assert!((var - 0.5).abs() < 1e-12);
        assert_eq!(m.mean_var(10).map(|v| v.0), Some(3.5));
    }
}
