//! Reading LAMMPS/LIGGGHTS `dump custom` text (DESIGN §5, `reference/ENGINES.md`).

pub mod frame;

pub use frame::{Boundary, Frame, SimBox};
