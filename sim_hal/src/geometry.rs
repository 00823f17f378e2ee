//! Distances between the robot's disc and the world's obstacles.

use settings::world::Obstacle;

/// Distance from (x, y) to the obstacle's boundary; negative inside.
pub fn signed_distance(obstacle: &Obstacle, x: f64, y: f64) -> f64 {
    obstacle.signed_distance(x, y)
}

#[cfg(test)]
mod tests {
    use super::*;
    use settings::world::{Circle, Polygon};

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
