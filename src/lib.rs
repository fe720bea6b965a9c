//! `espm`: forces on a plough in a granular bed by the extended strain path method
//! (Sonar, Modi & Sharma, J. Fluid Mech. 2019). See `ARCHITECTURE.md` for the stages.

pub mod bridge;
pub mod calibrate;
pub mod cli;
pub mod corrections;
pub mod deck;
pub mod dem;
pub mod dump;
pub mod grid;
pub mod inclined;
pub mod kinematics;
pub mod kinetics;
pub mod output;
pub mod pipeline;
pub mod plot;
pub mod predictors;
pub mod progress;
pub mod reproduce;
pub mod scene;
pub mod smooth;
pub mod studies;
pub mod util;
pub mod validation;
