//! What the tool tip touches: a [`ContactModel`] gives, for a tip position, the contact's depth,
//! normal and stiffness; the arm world turns it into the force F = K · depth · n. The plane
//! [`Surface`] is one model (the tip a point, as before); the table-top scene of
//! [`crate::tabletop`] is another (the tip a sphere, rigid parts and foams).

use super::Surface;

/// One contact of the tool tip.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contact {
    /// How far the tip is inside the undeformed surface, m (> 0 in contact).
    pub depth_m: f64,
    /// Outward unit normal of the surface at the contact, base frame.
    pub normal: [f64; 3],
    /// The (secant) stiffness the tip feels there, N/m: the force is stiffness · depth.
    pub stiffness_npm: f64,
    /// The point of the undeformed surface nearest the tip, base frame, m.
    pub point: [f64; 3],
    /// The index of the foam slab touched, if a foam ([`crate::tabletop::Scene::foams`]).
    pub foam: Option<usize>,
}

impl Contact {
    /// The contact force on the tool, base frame, N: K · depth · n.
    pub fn force_n(&self) -> [f64; 3] {
        let f = self.stiffness_npm * self.depth_m;
        self.normal.map(|c| c * f)
    }
}

/// Something the tool tip can touch.
pub trait ContactModel {
    /// The contact of a tip at `tip` (base frame, m), or `None` out of contact.
    fn contact(&self, tip: [f64; 3]) -> Option<Contact>;
}

impl ContactModel for Surface {
    fn contact(&self, tip: [f64; 3]) -> Option<Contact> {
        let d: f64 = (0..3)
            .map(|k| (tip[k] - self.point[k]) * self.normal[k])
            .sum();
        let depth = -d;
        (depth > 0.0).then(|| Contact {
            depth_m: depth,
            normal: self.normal,
            stiffness_npm: self.stiffness_npm,
            point: core::array::from_fn(|k| tip[k] - d * self.normal[k]),
            foam: None,
        })
    }
}
