//! Distances between the robot's disc and the world's obstacles.

use settings::world::{Circle, Obstacle, Polygon};

/// Distance from (x, y) to the obstacle's boundary; negative inside.
pub fn signed_distance(obstacle: &Obstacle, x: f64, y: f64) -> f64 {
    match obstacle {
        Obstacle::Circle(c) => circle_distance(c, x, y),
        Obstacle::Polygon(p) => polygon_distance(p, x, y),
    }
}

fn circle_distance(c: &Circle, x: f64, y: f64) -> f64 {
    (x - c.x).hypot(y - c.y) - c.r
}

fn polygon_distance(p: &Polygon, x: f64, y: f64) -> f64 {
    let n = p.points.len();
    if n == 0 {
        return f64::INFINITY;
    }
    let mut d = f64::INFINITY;
    let mut inside = false;
    for i in 0..n {
        let [ax, ay] = p.points[i];
        let [bx, by] = p.points[(i + 1) % n];
        d = d.min(segment_distance(ax, ay, bx, by, x, y));
        // Even-odd rule.
        if (ay > y) != (by > y) && x < ax + (y - ay) * (bx - ax) / (by - ay) {
            inside = !inside;
        }
    }
    if inside { -d } else { d }
}

/// Distance from (x, y) to the segment a-b.
pub fn segment_distance(ax: f64, ay: f64, bx: f64, by: f64, x: f64, y: f64) -> f64 {
    let (dx, dy) = (bx - ax, by - ay);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((x - ax) * dx + (y - ay) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (x - (ax + t * dx)).hypot(y - (ay + t * dy))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn circle_and_square_distances() {
        let c = Obstacle::Circle(Circle {
            x: 0.0,
            y: 0.0,
            r: 1.0,
        });
        assert!((signed_distance(&c, 3.0, 0.0) - 2.0).abs() < 1e-12);
        assert!((signed_distance(&c, 0.0, 0.0) + 1.0).abs() < 1e-12);
        let sq = Obstacle::Polygon(Polygon {
            points: vec![[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]],
        });
        assert!((signed_distance(&sq, 3.0, 1.0) - 1.0).abs() < 1e-12);
        assert!((signed_distance(&sq, 1.0, 1.5) + 0.5).abs() < 1e-12);
        assert!((signed_distance(&sq, 3.0, 3.0) - 2f64.sqrt()).abs() < 1e-12);
    }
}
