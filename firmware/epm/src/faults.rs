//! Latched faults: a set of bits, one per cause, as the protocol carries them.

/// The latched faults. Once set, a bit stays until an explicit clear that the driver accepts
/// (see [`crate::PulseDriver`]); while any is set, no pulse fires and the charger stays off.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
pub struct Faults(pub u8);

impl Faults {
    /// No fault.
    pub const NONE: Faults = Faults(0);
    /// The coil current passed the trip during a pulse; the pulse was cut short.
    pub const OVER_CURRENT: Faults = Faults(1 << 0);
    /// The charger was enabled but the capacitor did not reach the ready voltage in time.
    pub const NOT_CHARGING: Faults = Faults(1 << 1);
    /// The H-bridge's gate driver reported a fault (its fault pin).
    pub const BRIDGE: Faults = Faults(1 << 2);
    /// The main loop stalled while a pulse was on, or the board was reset by its watchdog.
    pub const WATCHDOG: Faults = Faults(1 << 3);
    /// Every fault bit this firmware sets.
    pub const ALL: Faults = Faults(0b1111);

    /// True when no fault is latched.
    pub const fn is_empty(self) -> bool {
        self.0 == 0
    }

    /// True when every bit of `other` is set here.
    pub const fn contains(self, other: Faults) -> bool {
        self.0 & other.0 == other.0
    }

    /// Sets the bits of `other`.
    pub fn insert(&mut self, other: Faults) {
        self.0 |= other.0;
    }

    /// Clears the bits of `other`.
    pub fn remove(&mut self, other: Faults) {
        self.0 &= !other.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bits_insert_and_remove() {
        let mut f = Faults::NONE;
        assert!(f.is_empty());
        f.insert(Faults::BRIDGE);
        f.insert(Faults::WATCHDOG);
        assert!(f.contains(Faults::BRIDGE) && !f.contains(Faults::OVER_CURRENT));
        f.remove(Faults::BRIDGE);
        assert_eq!(f, Faults::WATCHDOG);
        assert!(Faults::ALL.contains(Faults::NOT_CHARGING));
    }
}
