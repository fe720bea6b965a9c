//! One dump frame: what every reader fills (struct of arrays, columns by header name).

/// Boundary flag of one box face (LAMMPS `p`, `f`, `s`, `m`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Boundary {
    Periodic,
    Fixed,
    Shrink,
    ShrinkMin,
}

/// The simulation box of a frame.
#[derive(Debug, Clone, PartialEq)]
pub struct SimBox {
    /// Lower and upper bounds per axis. For a triclinic box these are xlo, xhi, … of the
    /// parallelepiped (the bounding box of the header converted back), not the bounding box.
    pub lo: [f64; 3],
    pub hi: [f64; 3],
    /// Tilt factors xy, xz, yz of a triclinic box.
    pub tilt: Option<[f64; 3]>,
    /// Boundary flags per axis, (low face, high face).
    pub boundary: [(Boundary, Boundary); 3],
}

impl SimBox {
    /// Whether axis `a` is periodic.
    pub fn periodic(&self, a: usize) -> bool {
        self.boundary[a].0 == Boundary::Periodic
    }
    /// Box length along axis `a`.
    pub fn length(&self, a: usize) -> f64 {
        self.hi[a] - self.lo[a]
    }
}

/// A frame of `dump custom` data. Positions are absolute (scaled or unwrapped columns are
/// converted by the reader); optional columns are `None` when the dump lacks them.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    pub timestep: u64,
    pub sim_box: SimBox,
    /// Column names in header order, as written.
    pub columns: Vec<String>,
    pub id: Vec<u64>,
    /// Atom type (1 when the dump has no `type` column).
    pub kind: Vec<i64>,
    /// Positions x, y, z (z is 0 when absent).
    pub pos: [Vec<f64>; 3],
    pub vel: Option<[Vec<f64>; 3]>,
    pub force: Option<[Vec<f64>; 3]>,
    /// Radius (from `radius`, or half of `diameter`).
    pub radius: Option<Vec<f64>>,
    /// Every other column, by name.
    pub extra: Vec<(String, Vec<f64>)>,
}

impl Frame {
    /// Number of atoms.
    pub fn len(&self) -> usize {
        self.id.len()
    }
    /// True when the frame holds no atoms.
    pub fn is_empty(&self) -> bool {
        self.id.is_empty()
    }
    /// An extra column by name.
    pub fn extra(&self, name: &str) -> Option<&[f64]> {
        self.extra
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_slice())
    }
}
