//! What a `dump custom` column name means: the role of each name of the `ITEM: ATOMS` line,
//! shared by the reader (which column fills which `Frame` field) and the writer.

/// How a position column is written (LAMMPS `dump custom` keywords).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum PosStyle {
    /// `x y z`: absolute, wrapped into a periodic box.
    Wrapped,
    /// `xu yu zu`: absolute, unwrapped across periodic boundaries.
    Unwrapped,
    /// `xs ys zs`: fractions of the box (triclinic: of the edge vectors).
    Scaled,
    /// `xsu ysu zsu`: scaled and unwrapped.
    ScaledUnwrapped,
}

impl PosStyle {
    /// All styles, in the reader's order of preference.
    pub const ALL: [PosStyle; 4] = [
        PosStyle::Wrapped,
        PosStyle::Unwrapped,
        PosStyle::Scaled,
        PosStyle::ScaledUnwrapped,
    ];

    /// Whether values are fractions of the box.
    pub fn scaled(self) -> bool {
        matches!(self, PosStyle::Scaled | PosStyle::ScaledUnwrapped)
    }

    /// The column name of axis `a` (0, 1, 2) in this style.
    pub fn name(self, a: usize) -> &'static str {
        const NAMES: [[&str; 3]; 4] = [
            ["x", "y", "z"],
            ["xu", "yu", "zu"],
            ["xs", "ys", "zs"],
            ["xsu", "ysu", "zsu"],
        ];
        NAMES[self as usize][a]
    }
}

/// Which columns a reader converts; the others are stepped over. A run that uses only part
/// of a dump (eq. 4.1 needs ids, types, positions in the plane, radii and the plough's
/// forces, not velocities nor the grains' forces) reads it faster. Skipped columns are still checked for stray
/// characters (`nan`, `inf`, words, binary data are errors), but not converted: a malformed
/// number made of number characters (`1.2.3`) in a skipped column goes unnoticed, as with
/// pandas' `usecols`. `id`, `type` and the radius are always read.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Wanted {
    /// Axes (x, y, z) of positions, velocities and forces. A position axis that is not wanted
    /// reads as zeros, like one the dump lacks; scaled positions are read on every axis
    /// (a triclinic box mixes them).
    pub axes: [bool; 3],
    /// Velocity columns (otherwise the frame has none).
    pub velocities: bool,
    /// Force columns: of which rows.
    pub forces: ForceRows,
    /// Extra columns kept, by name; `None` keeps all.
    pub extras: Option<Vec<String>>,
}

/// The rows whose forces are converted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ForceRows {
    /// None: the frame has no forces.
    None,
    /// Every row.
    All,
    /// Rows of this atom type (the plough's); the forces of other rows read as NaN.
    OfType(i64),
}

impl Default for Wanted {
    /// Every column.
    fn default() -> Self {
        Wanted {
            axes: [true; 3],
            velocities: true,
            forces: ForceRows::All,
            extras: None,
        }
    }
}

impl Wanted {
    /// Whether a column of role `role` and name `name` is converted.
    pub fn converts(&self, role: Role, name: &str) -> bool {
        match role {
            Role::Id | Role::Type | Role::Radius | Role::Diameter => true,
            Role::Pos(style, a) => self.axes[a] || style.scaled(),
            Role::Vel(a) => self.velocities && self.axes[a],
            Role::Force(a) => self.forces != ForceRows::None && self.axes[a],
            Role::Extra => self
                .extras
                .as_ref()
                .is_none_or(|keep| keep.iter().any(|k| k == name)),
        }
    }
}

/// The meaning of one column name.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// `id`: the atom id (an unsigned integer).
    Id,
    /// `type`: the atom type (an integer).
    Type,
    /// A position component along an axis, in a style.
    Pos(PosStyle, usize),
    /// `vx`, `vy`, `vz`.
    Vel(usize),
    /// `fx`, `fy`, `fz`.
    Force(usize),
    /// `radius`.
    Radius,
    /// `diameter` (the frame stores the radius).
    Diameter,
    /// Any other column, kept by name.
    Extra,
}

/// The role of column `name`.
pub fn role(name: &str) -> Role {
    match name {
        "id" => Role::Id,
        "type" => Role::Type,
        "vx" => Role::Vel(0),
        "vy" => Role::Vel(1),
        "vz" => Role::Vel(2),
        "fx" => Role::Force(0),
        "fy" => Role::Force(1),
        "fz" => Role::Force(2),
        "radius" => Role::Radius,
        "diameter" => Role::Diameter,
        _ => PosStyle::ALL
            .iter()
            .find_map(|&s| (0..3).find(|&a| s.name(a) == name).map(|a| Role::Pos(s, a)))
            .unwrap_or(Role::Extra),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_map_to_roles() {
        assert_eq!(role("id"), Role::Id);
        assert_eq!(role("zs"), Role::Pos(PosStyle::Scaled, 2));
        assert_eq!(role("ysu"), Role::Pos(PosStyle::ScaledUnwrapped, 1));
        assert_eq!(role("xu"), Role::Pos(PosStyle::Unwrapped, 0));
        assert_eq!(role("vy"), Role::Vel(1));
        assert_eq!(role("diameter"), Role::Diameter);
        assert_eq!(role("c_stress[1]"), Role::Extra);
        assert_eq!(role("ix"), Role::Extra);
    }
}
