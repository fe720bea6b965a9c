//! The built-in 2D DEM of the plough scene (paper §3, Table 1).

use serde::{Deserialize, Serialize};

/// Settings of the built-in DEM (`[dem]` in the scene); other engines ignore them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DemSettings {
    /// Seed of the random bed preparation.
    #[serde(default = "default_seed")]
    pub seed: u64,
}

fn default_seed() -> u64 {
    1
}

impl Default for DemSettings {
    fn default() -> Self {
        toml::from_str("").expect("defaults of [dem]")
    }
}

impl DemSettings {
    /// Checks every value; the error names the key.
    pub fn validate(&self) -> Result<(), (String, String)> {
        Ok(())
    }
}
