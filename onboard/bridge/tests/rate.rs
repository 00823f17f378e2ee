//! The rate limiter on a clock the test drives: never more than the rate on average (one more
//! within a second at the most: half a period of tolerance), a jittered stream at the rate passes
//! whole, the first message and the first after a silence go at once.

use bridge::RateLimiter;

const MS: u64 = 1_000_000;

/// The times (ms) at which messages every `every_ms` over `span_ms` are admitted at `hz`.
fn admitted(hz: f64, every_ms: u64, span_ms: u64) -> Vec<u64> {
    let mut r = RateLimiter::new(hz);
    (0..span_ms)
        .step_by(every_ms as usize)
        .filter(|&t| r.admit(t * MS))
        .collect()
}

#[test]
fn a_fast_stream_is_thinned_to_the_rate() {
    let a = admitted(10.0, 1, 10_000);
    // The rate over ten seconds, plus the tolerance's one.
    assert_eq!(a.len(), 101);
    assert_eq!(&a[..3], &[0, 50, 150]);
    // In no window of a second are there more than eleven, and never two within half a period.
    for (i, &t) in a.iter().enumerate() {
        let in_window = a[i..].iter().take_while(|&&u| u < t + 1000).count();
        assert!(in_window <= 11, "{in_window} within a second of {t} ms");
    }
    assert!(a.windows(2).all(|w| w[1] - w[0] >= 50), "{a:?}");
    // A rate whose period is not a whole number of ns rounds up, never lets more through.
    let a = admitted(3.0, 1, 10_000);
    assert_eq!(a.len(), 31);
    assert!(a.windows(2).all(|w| w[1] - w[0] >= 167), "{a:?}");
}

#[test]
fn a_slow_stream_passes_whole() {
    assert_eq!(admitted(10.0, 250, 2_000).len(), 8);
    // Exactly at the period is allowed.
    assert_eq!(admitted(10.0, 100, 1_000).len(), 10);
}

#[test]
fn a_jittered_stream_at_the_rate_passes_whole() {
    // 15 Hz frames (66.7 ms) made on the 100 Hz loop's cycles, so up to 10 ms early or late,
    // under a 15 Hz limit (peak-to-peak jitter within the half period of tolerance).
    let mut r = RateLimiter::new(15.0);
    let mut passed = 0;
    for k in 0..150u64 {
        let jitter = [0i64, -10, 8, -6, 10, -3][k as usize % 6];
        let t = (k as f64 * 1e9 / 15.0) as i64 + 1_000 * MS as i64 + jitter * MS as i64;
        passed += u32::from(r.admit(t as u64));
    }
    assert_eq!(passed, 150);
}

#[test]
fn the_first_after_a_silence_goes_at_once_and_a_clock_step_back_admits_nothing() {
    let mut r = RateLimiter::new(2.0);
    assert_eq!(r.period_ns(), 500 * MS);
    assert!(r.admit(1_000 * MS));
    assert!(!r.admit(1_200 * MS));
    assert!(r.admit(9_000 * MS));
    assert!(!r.admit(100 * MS));
    assert!(r.admit(9_500 * MS));
}
