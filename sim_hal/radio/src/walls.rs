//! Walls: segments that attenuate every ray crossing them by a fixed number of dB.

/// One wall segment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wall {
    /// One end, m.
    pub a: [f64; 2],
    /// The other end, m.
    pub b: [f64; 2],
    /// Loss of a ray through it, dB.
    pub attenuation_db: f64,
}

fn cross(o: [f64; 2], p: [f64; 2], q: [f64; 2]) -> f64 {
    (p[0] - o[0]) * (q[1] - o[1]) - (p[1] - o[1]) * (q[0] - o[0])
}

impl Wall {
    /// True when the segment `p`-`q` properly crosses the wall (touching an end does not count).
    pub fn crosses(&self, p: [f64; 2], q: [f64; 2]) -> bool {
        let d1 = cross(self.a, self.b, p);
        let d2 = cross(self.a, self.b, q);
        let d3 = cross(p, q, self.a);
        let d4 = cross(p, q, self.b);
        d1 * d2 < 0.0 && d3 * d4 < 0.0
    }
}

/// Total loss of the ray `p`-`q` through `walls`, dB, and whether it is in line of sight.
pub fn ray_loss(walls: &[Wall], p: [f64; 2], q: [f64; 2]) -> (f64, bool) {
    let mut loss = 0.0;
    let mut los = true;
    for w in walls {
        if w.crosses(p, q) {
            loss += w.attenuation_db;
            los = false;
        }
    }
    (loss, los)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crossing_is_proper_intersection() {
        let w = Wall {
            a: [0.0, -1.0],
            b: [0.0, 1.0],
            attenuation_db: 6.0,
        };
        assert!(w.crosses([-1.0, 0.0], [1.0, 0.0]));
        assert!(!w.crosses([-1.0, 0.0], [-0.5, 0.0]));
        assert!(!w.crosses([-1.0, 2.0], [1.0, 2.0]));
        assert_eq!(ray_loss(&[w, w], [-1.0, 0.0], [1.0, 0.0]), (12.0, false));
        assert_eq!(ray_loss(&[w], [1.0, 0.0], [2.0, 0.0]), (0.0, true));
    }
}
