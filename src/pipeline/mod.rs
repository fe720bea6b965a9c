//! The ESPM pipeline from dumps to forces (DESIGN §2), one stage after another.

pub mod collect;

pub use collect::{CollectSettings, Collected, FrameSource, collect};
pub mod post;
pub mod run;
pub mod velocity_csv;

pub use run::{Plan, Report, run_dumps};
pub mod plots;
pub mod sensitivity;
