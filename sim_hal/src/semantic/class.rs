//! The semantic classes of the district and their ids in a segmented frame.

/// A semantic class; `as u8` is its id in [`super::SegmentedFrame::class`].
///
/// The set follows the reference's Airsim data (annex G §IV-B: street, building, car, fence,
/// hedge, tree used; signs and others rejected) plus the sidewalk and pole of SYNTHIA, and
/// terrain for the unbuilt ground inside blocks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[repr(u8)]
pub enum SemanticClass {
    /// Nothing within range (sky, or beyond the camera's range).
    Void = 0,
    /// The carriageway.
    Street = 1,
    /// The pavement between the street and the blocks.
    Sidewalk = 2,
    /// Unbuilt ground inside a block (lawn, yard).
    Terrain = 3,
    /// A building.
    Building = 4,
    /// A parked car.
    Car = 5,
    /// A fence along a lot's edge.
    Fence = 6,
    /// A hedge along a block's front.
    Hedge = 7,
    /// A street tree.
    Tree = 8,
    /// A lamp pole.
    Pole = 9,
    /// A traffic sign (pole and plate).
    Sign = 10,
}

impl SemanticClass {
    /// Every class, in id order.
    pub const ALL: [SemanticClass; 11] = [
        Self::Void,
        Self::Street,
        Self::Sidewalk,
        Self::Terrain,
        Self::Building,
        Self::Car,
        Self::Fence,
        Self::Hedge,
        Self::Tree,
        Self::Pole,
        Self::Sign,
    ];

    /// The class of an id, if it is one.
    pub fn from_id(id: u8) -> Option<Self> {
        Self::ALL.get(usize::from(id)).copied()
    }

    /// The id in a segmented frame.
    pub fn id(self) -> u8 {
        self as u8
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_round_trip() {
        for c in SemanticClass::ALL {
            assert_eq!(SemanticClass::from_id(c.id()), Some(c));
        }
        assert_eq!(SemanticClass::from_id(11), None);
    }
}
