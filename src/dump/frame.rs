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
    /// Tilt factors xy, xz, yz (zero for an orthogonal box).
    pub fn tilts(&self) -> [f64; 3] {
        self.tilt.unwrap_or([0.0; 3])
    }
    /// Absolute position of scaled (fractional) coordinates `s`: r = lo + s·(a, b, c), with
    /// edge vectors a = (lx, 0, 0), b = (xy, ly, 0), c = (xz, yz, lz).
    pub fn unscale(&self, s: [f64; 3]) -> [f64; 3] {
        let [xy, xz, yz] = self.tilts();
        [
            self.lo[0] + s[0] * self.length(0) + s[1] * xy + s[2] * xz,
            self.lo[1] + s[1] * self.length(1) + s[2] * yz,
            self.lo[2] + s[2] * self.length(2),
        ]
    }
    /// Scaled coordinates of absolute position `r` (the inverse of [`SimBox::unscale`]).
    pub fn scale(&self, r: [f64; 3]) -> [f64; 3] {
        let [xy, xz, yz] = self.tilts();
        let s2 = (r[2] - self.lo[2]) / self.length(2);
        let s1 = (r[1] - self.lo[1] - s2 * yz) / self.length(1);
        let s0 = (r[0] - self.lo[0] - s1 * xy - s2 * xz) / self.length(0);
        [s0, s1, s2]
    }
    /// The axis-aligned bounding box (lo, hi) of the box, as a triclinic dump header writes
    /// it (LAMMPS `dump custom`: xlo_bound = xlo + min(0, xy, xz, xy + xz), …).
    pub fn bounding_box(&self) -> ([f64; 3], [f64; 3]) {
        let [xy, xz, yz] = self.tilts();
        let xs = [0.0, xy, xz, xy + xz];
        let min = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min);
        let max = |v: &[f64]| v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        (
            [self.lo[0] + min(&xs), self.lo[1] + yz.min(0.0), self.lo[2]],
            [self.hi[0] + max(&xs), self.hi[1] + yz.max(0.0), self.hi[2]],
        )
    }
}

impl Default for SimBox {
    /// The unit box [0, 1)³, fixed boundaries.
    fn default() -> Self {
        SimBox {
            lo: [0.0; 3],
            hi: [1.0; 3],
            tilt: None,
            boundary: [(Boundary::Fixed, Boundary::Fixed); 3],
        }
    }
}

/// A frame of `dump custom` data. Positions are absolute (scaled or unwrapped columns are
/// converted by the reader); optional columns are `None` when the dump lacks them.
#[derive(Debug, Clone, PartialEq, Default)]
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
