//! Reading LAMMPS/LIGGGHTS `dump custom` text (DESIGN §5, `reference/ENGINES.md`).

pub mod columns;
pub mod error;
pub mod frame;
pub mod header;
pub mod rows;
pub mod write;

pub use error::{DumpError, ParseError, ParseErrorKind};
pub use frame::{Boundary, Frame, SimBox};
pub use rows::parse_frame;
pub use write::{Style, WriteError, write_frame};
