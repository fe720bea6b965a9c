//! Reading LAMMPS/LIGGGHTS `dump custom` text (DESIGN §5, `reference/ENGINES.md`).

pub mod columns;
pub mod frame;
pub mod write;

pub use frame::{Boundary, Frame, SimBox};
pub use write::{Style, WriteError, write_frame};
