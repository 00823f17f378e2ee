//! The street grid: street centre lines along x and y with randomised block sizes between them,
//! and the class of the ground at any point.

use super::SemanticClass;

/// Street centre lines and widths of a district.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct StreetGrid {
    /// x of the streets running along y (increasing), metres.
    pub xs: Vec<f64>,
    /// y of the streets running along x (increasing), metres.
    pub ys: Vec<f64>,
    /// Carriageway width, metres.
    pub street_width: f64,
    /// Pavement width on each side, metres.
    pub sidewalk_width: f64,
}

impl StreetGrid {
    /// Distance from a coordinate to the nearest line of `lines`.
    fn nearest(lines: &[f64], v: f64) -> f64 {
        lines
            .iter()
            .map(|l| (v - l).abs())
            .fold(f64::INFINITY, f64::min)
    }

    /// Whether (x, y) lies inside the district's outer streets.
    pub fn contains(&self, x: f64, y: f64) -> bool {
        let (Some(x0), Some(x1), Some(y0), Some(y1)) = (
            self.xs.first(),
            self.xs.last(),
            self.ys.first(),
            self.ys.last(),
        ) else {
            return false;
        };
        let m = self.street_width / 2.0 + self.sidewalk_width;
        x >= x0 - m && x <= x1 + m && y >= y0 - m && y <= y1 + m
    }

    /// Class of the ground at (x, y): street, sidewalk, or terrain inside blocks and outside.
    pub fn ground_class(&self, x: f64, y: f64) -> SemanticClass {
        if !self.contains(x, y) {
            return SemanticClass::Terrain;
        }
        let d = Self::nearest(&self.xs, x).min(Self::nearest(&self.ys, y));
        if d <= self.street_width / 2.0 {
            SemanticClass::Street
        } else if d <= self.street_width / 2.0 + self.sidewalk_width {
            SemanticClass::Sidewalk
        } else {
            SemanticClass::Terrain
        }
    }

    /// The blocks' usable rectangles inside the pavements: `[x0, y0, x1, y1]`.
    pub fn blocks(&self) -> Vec<[f64; 4]> {
        let m = self.street_width / 2.0 + self.sidewalk_width;
        let mut out = Vec::new();
        for wx in self.xs.windows(2) {
            for wy in self.ys.windows(2) {
                out.push([wx[0] + m, wy[0] + m, wx[1] - m, wy[1] - m]);
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ground_classes_across_a_street() {
        let g = StreetGrid {
            xs: vec![0.0, 50.0],
            ys: vec![0.0, 60.0],
            street_width: 10.0,
            sidewalk_width: 3.0,
        };
        assert_eq!(g.ground_class(0.0, 30.0), SemanticClass::Street);
        assert_eq!(g.ground_class(6.0, 30.0), SemanticClass::Sidewalk);
        assert_eq!(g.ground_class(25.0, 30.0), SemanticClass::Terrain);
        assert_eq!(g.ground_class(25.0, 59.0), SemanticClass::Street);
        assert_eq!(g.blocks(), vec![[8.0, 8.0, 42.0, 52.0]]);
    }
}
