//! The EPM gripper's physics under the MAV (the picking paper, §V-A and B): about 30 N of
//! holding force with both magnetic cycles closed, and a grip offset from the object's centre of
//! gravity beyond which a lift loses the object.
//!
//! Table III measured the offset limits under a 0.8 g vertical acceleration: 81 mm for the bent
//! 165 × 165 × 2 mm plate of 520 g, 30 mm for the flat 150 × 150 × 4 mm plate of 870 g; statically
//! either lifts at any offset up to its border. Between the two the paper has no data; ours is a
//! linear interpolation of the limit from the border (no extra acceleration) to table III's value
//! (0.8 g and above). The holding force also bounds the load: the object is lost when its weight
//! plus its inertia exceeds it.

use super::model::G;

/// An object the gripper can hold.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GripObject {
    /// Mass, kg.
    pub mass_kg: f64,
    /// Half the side: the largest offset at which the legs still touch it, m.
    pub border_m: f64,
    /// Table III's largest offset under a 0.8 g lift, m.
    pub offset_limit_08g_m: f64,
}

/// Table III's bent plate: 165 × 165 × 2 mm, 520 g, bent 30°, 81 mm.
pub const BENT_PLATE: GripObject = GripObject {
    mass_kg: 0.520,
    border_m: 0.0825,
    offset_limit_08g_m: 0.081,
};

/// Table III's flat plate: 150 × 150 × 4 mm, 870 g, 30 mm.
pub const FLAT_PLATE: GripObject = GripObject {
    mass_kg: 0.870,
    border_m: 0.075,
    offset_limit_08g_m: 0.030,
};

/// The holding force with all legs on the object, N (§V-A: about 30 N; half with one cycle).
pub const HOLDING_FORCE_N: f64 = 30.0;

impl GripObject {
    /// The largest offset that holds under an upward acceleration of `a_up` (m/s², beyond
    /// gravity), m.
    pub fn offset_limit_m(&self, a_up: f64) -> f64 {
        let k = (a_up.max(0.0) / (0.8 * G)).min(1.0);
        self.border_m - k * (self.border_m - self.offset_limit_08g_m)
    }
}

/// Why a held object was lost.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Loss {
    /// Weight and inertia beyond the holding force.
    Force,
    /// The grip offset beyond what the acceleration allows.
    Offset,
}

/// A gripper holding an object or not.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Gripper {
    /// The held object and the grip's offset from its centre of gravity, m.
    pub held: Option<(GripObject, f64)>,
    /// The holding force, N (30 with both magnetic cycles closed).
    pub holding_force_n: f64,
}

impl Gripper {
    /// Empty, with [`HOLDING_FORCE_N`].
    pub fn new() -> Self {
        Self {
            held: None,
            holding_force_n: HOLDING_FORCE_N,
        }
    }

    /// Grips `obj` at `offset_m` from its centre (the magnet on, in contact); false when the
    /// legs miss it.
    pub fn grip(&mut self, obj: GripObject, offset_m: f64) -> bool {
        if offset_m.abs() > obj.border_m {
            return false;
        }
        self.held = Some((obj, offset_m.abs()));
        true
    }

    /// The magnet off: the object drops.
    pub fn release(&mut self) {
        self.held = None;
    }

    /// One step at the vehicle's vertical acceleration `a_up` (m/s² ENU, gravity removed):
    /// the object's force on the vehicle (N, ENU), or the reason it was lost.
    pub fn step(&mut self, a_up: f64) -> Result<[f64; 3], Loss> {
        let Some((obj, offset)) = self.held else {
            return Ok([0.0; 3]);
        };
        let pull = obj.mass_kg * (G + a_up);
        if pull > self.holding_force_n {
            self.held = None;
            return Err(Loss::Force);
        }
        if offset > obj.offset_limit_m(a_up) {
            self.held = None;
            return Err(Loss::Offset);
        }
        Ok([0.0, 0.0, -pull])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_iii_cutoffs_hold_under_08g_and_statically_any_offset_lifts() {
        for (obj, inside, beyond) in [(BENT_PLATE, 0.075, 0.082), (FLAT_PLATE, 0.028, 0.035)] {
            let mut g = Gripper::new();
            assert!(g.grip(obj, inside));
            let f = g.step(0.8 * G).expect("inside the cutoff holds");
            assert!((f[2] + obj.mass_kg * 1.8 * G).abs() < 1e-9);
            let mut g = Gripper::new();
            assert!(g.grip(obj, beyond));
            assert_eq!(g.step(0.0).map(|_| ()), Ok(()), "static lift at any offset");
            assert_eq!(g.step(0.8 * G), Err(Loss::Offset));
            assert!(g.held.is_none());
        }
        assert!(!Gripper::new().grip(FLAT_PLATE, 0.08), "beyond the border");
    }

    #[test]
    fn more_than_the_holding_force_drops_it() {
        let heavy = GripObject {
            mass_kg: 2.5,
            ..FLAT_PLATE
        };
        let mut g = Gripper::new();
        assert!(g.grip(heavy, 0.0));
        assert!(g.step(0.0).is_ok(), "24.5 N holds");
        assert_eq!(g.step(3.0), Err(Loss::Force), "32 N does not");
        let mut one_cycle = Gripper {
            holding_force_n: HOLDING_FORCE_N / 2.0,
            ..Gripper::new()
        };
        assert!(one_cycle.grip(heavy, 0.0));
        assert_eq!(one_cycle.step(0.0), Err(Loss::Force));
    }
}
