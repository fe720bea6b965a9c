//! The ESPM pipeline from dumps to forces (DESIGN §2), one stage after another.

pub mod collect;

pub use collect::{CollectSettings, Collected, FrameSource, collect};
pub mod velocity_csv;
