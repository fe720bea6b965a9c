//! What a field measures, and its unit in the scene's unit system (the `units` attribute of
//! every dataset of `fields.h5`).
//!
//! The code does no unit conversion (docs/METHOD.md §3, "Units"): a field's unit is the one
//! its quantity has in the scene's system. SI names are the SI units; `lj` names say which
//! nondimensional quantity it is (g = 1, lengths in the scene's own unit, the grain
//! diameters'). A stress is ρ g × length with the scene's density: Pa for a density per volume,
//! N/m for one per area.

use crate::scene::Units;

/// The physical quantity of a field or coordinate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// X, Y.
    Length,
    /// V.
    Velocity,
    /// a = (V·∇)V.
    Acceleration,
    /// L = ∇V, D, |D|, tr D, spin (1/time).
    Rate,
    /// p and σ.
    Stress,
}

/// Every quantity, in the order of [`Quantity::name`]'s table.
const ALL: [Quantity; 5] = [
    Quantity::Length,
    Quantity::Velocity,
    Quantity::Acceleration,
    Quantity::Rate,
    Quantity::Stress,
];

/// The text of the root attribute `units_note` of `fields.h5`.
pub const UNITS_NOTE: &str = "lj: nondimensional, g = 1, lengths in the scene's unit (the grain \
     diameters'); si: SI. A stress is rho g times a length with the scene's density: Pa for a \
     density per volume, N/m for one per area";

impl Quantity {
    /// The quantity's name (the `quantity` attribute of a dataset).
    pub fn name(self) -> &'static str {
        match self {
            Quantity::Length => "length",
            Quantity::Velocity => "velocity",
            Quantity::Acceleration => "acceleration",
            Quantity::Rate => "rate",
            Quantity::Stress => "stress",
        }
    }

    /// The quantity named `name` (as [`Quantity::name`] writes it).
    pub fn parse(name: &str) -> Option<Quantity> {
        ALL.into_iter().find(|q| q.name() == name)
    }

    /// The quantity's unit in the system `units` (the `units` attribute of a dataset).
    pub fn unit(self, units: Units) -> &'static str {
        match (units, self) {
            (Units::Si, Quantity::Length) => "m",
            (Units::Si, Quantity::Velocity) => "m/s",
            (Units::Si, Quantity::Acceleration) => "m/s^2",
            (Units::Si, Quantity::Rate) => "1/s",
            (Units::Si, Quantity::Stress) => "Pa",
            (Units::Lj, Quantity::Length) => "lj length",
            (Units::Lj, Quantity::Velocity) => "lj length/time",
            (Units::Lj, Quantity::Acceleration) => "lj length/time^2",
            (Units::Lj, Quantity::Rate) => "lj 1/time",
            (Units::Lj, Quantity::Stress) => "lj stress",
        }
    }
}

/// The name of a unit system as the scene spells it (`fields.h5`'s root attribute `units`).
pub fn system_name(units: Units) -> &'static str {
    match units {
        Units::Lj => "lj",
        Units::Si => "si",
    }
}

/// The unit system named `name` (as [`system_name`] writes it).
pub fn parse_system(name: &str) -> Option<Units> {
    [Units::Lj, Units::Si]
        .into_iter()
        .find(|&u| system_name(u) == name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_systems_round_trip() {
        for q in ALL {
            assert_eq!(Quantity::parse(q.name()), Some(q));
        }
        assert_eq!(Quantity::parse("speed"), None);
        for u in [Units::Lj, Units::Si] {
            assert_eq!(parse_system(system_name(u)), Some(u));
        }
        assert_eq!(parse_system("cgs"), None);
    }

    #[test]
    fn units_follow_the_system() {
        assert_eq!(Quantity::Rate.unit(Units::Si), "1/s");
        assert_eq!(Quantity::Stress.unit(Units::Si), "Pa");
        assert_eq!(Quantity::Velocity.unit(Units::Lj), "lj length/time");
    }
}
