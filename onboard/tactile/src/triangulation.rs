//! The 2.5-D Delaunay triangulation of P_VRS (annex D §IV-A): triangles over the points' xy,
//! lifted to 3-D by the points' z. Large triangles cover the gaps of the cloud; their
//! barycentres are the random field's test set X_* and their normals the approach vectors.
//!
//! spade's bulk load (the reference used FADE25D); points that share an xy are merged by it
//! (one z kept), so duplicates are accepted, not an error.

use spade::{DelaunayTriangulation, HasPosition, Point2, Triangulation};

use crate::{Error, check_finite};

/// One Delaunay triangle lifted to 3-D.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Triangle {
    /// Its three vertices (points of P_VRS), m.
    pub vertices: [[f64; 3]; 3],
    /// Area of its xy projection, m².
    pub area_m2: f64,
    /// Barycentre of the 3-D triangle, m.
    pub barycentre: [f64; 3],
    /// Unit normal of the 3-D triangle pointing down, into the surface (z < 0): the approach
    /// vector of §IV-A. −z when the triangle is degenerate or vertical.
    pub approach: [f64; 3],
}

/// A vertex: its xy for spade, its z carried along.
struct Vertex {
    xy: Point2<f64>,
    z: f64,
}

impl HasPosition for Vertex {
    type Scalar = f64;

    fn position(&self) -> Point2<f64> {
        self.xy
    }
}

/// Normals with |n_z| below this are taken as vertical (no downward approach along them).
const MIN_NORMAL_Z: f64 = 1e-3;

/// Triangulates the points' xy; Err on a non-finite point or if no triangle exists.
pub fn triangulate(points: &[[f64; 3]]) -> Result<Vec<Triangle>, Error> {
    check_finite("point", points)?;
    if points.len() < 3 {
        return Err(Error::TooFewPoints {
            what: "triangulation",
            got: points.len(),
            need: 3,
        });
    }
    let vertices: Vec<Vertex> = points
        .iter()
        .map(|p| Vertex {
            xy: Point2::new(p[0], p[1]),
            z: p[2],
        })
        .collect();
    let dt: DelaunayTriangulation<Vertex> = DelaunayTriangulation::bulk_load(vertices)
        .map_err(|e| Error::Triangulation(format!("{e:?}")))?;
    let triangles: Vec<Triangle> = dt
        .inner_faces()
        .map(|face| {
            let v = face.vertices().map(|h| {
                let d = h.data();
                [d.xy.x, d.xy.y, d.z]
            });
            lift(v)
        })
        .collect();
    if triangles.is_empty() {
        return Err(Error::NoTriangles);
    }
    Ok(triangles)
}

/// Area, barycentre and downward unit normal of a triangle.
pub fn lift(vertices: [[f64; 3]; 3]) -> Triangle {
    let [a, b, c] = vertices;
    let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let w = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
    let n = [
        u[1] * w[2] - u[2] * w[1],
        u[2] * w[0] - u[0] * w[2],
        u[0] * w[1] - u[1] * w[0],
    ];
    let area_m2 = 0.5 * n[2].abs();
    let norm = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
    let approach = if norm > 0.0 && (n[2] / norm).abs() >= MIN_NORMAL_Z {
        let s = if n[2] > 0.0 { -1.0 } else { 1.0 } / norm;
        n.map(|c| c * s)
    } else {
        [0.0, 0.0, -1.0]
    };
    let barycentre = std::array::from_fn(|i| (a[i] + b[i] + c[i]) / 3.0);
    Triangle {
        vertices,
        area_m2,
        barycentre,
        approach,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_square_gives_two_triangles_of_half_its_area() {
        let t = triangulate(&[
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
        ])
        .expect("triangles");
        assert_eq!(t.len(), 2);
        for tri in &t {
            assert!((tri.area_m2 - 0.5).abs() < 1e-12);
            assert_eq!(tri.approach, [0.0, 0.0, -1.0]);
        }
    }

    #[test]
    fn a_slope_tilts_the_approach_into_it() {
        // z = x: the surface normal is (−1, 0, 1)/√2 up, so the approach is (1, 0, −1)/√2.
        let tri = lift([[0.0, 0.0, 0.0], [1.0, 0.0, 1.0], [0.0, 1.0, 0.0]]);
        let h = std::f64::consts::FRAC_1_SQRT_2;
        assert!(
            (tri.approach[0] - h).abs() < 1e-12
                && tri.approach[1].abs() < 1e-12
                && (tri.approach[2] + h).abs() < 1e-12
        );
        assert!((tri.barycentre[2] - 1.0 / 3.0).abs() < 1e-12);
    }

    #[test]
    fn degenerate_and_bad_input() {
        assert_eq!(
            lift([[0.0; 3], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]]).approach,
            [0.0, 0.0, -1.0]
        );
        assert!(matches!(
            triangulate(&[[0.0; 3], [1.0, 0.0, 0.0]]),
            Err(Error::TooFewPoints { .. })
        ));
        assert!(matches!(
            triangulate(&[[0.0; 3], [1.0, 0.0, 0.0], [f64::NAN, 1.0, 0.0]]),
            Err(Error::NotFinite { index: 2, .. })
        ));
        assert!(matches!(
            triangulate(&[[0.0; 3], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]]),
            Err(Error::NoTriangles)
        ));
        // Duplicate xy are merged, not an error.
        let t = triangulate(&[[0.0; 3], [0.0, 0.0, 0.1], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
            .expect("triangles");
        assert_eq!(t.len(), 1);
    }
}
