//! Loading parameter and mission files from disk (shell: the core only parses
//! text it is handed).

use crate::guidance::mission::{Mission, MissionError};
use crate::model::{Params, ParamsError};
use std::path::Path;

impl Params {
    /// Read, parse and validate a params file.
    pub fn load(path: &Path) -> Result<Self, ParamsError> {
        let text = std::fs::read_to_string(path).map_err(|source| ParamsError::Io {
            file: path.to_path_buf(),
            source,
        })?;
        Self::from_toml_str(&text, path)
    }
}

impl Mission {
    /// Read and validate a mission file.
    pub fn load(path: &Path) -> Result<Self, MissionError> {
        let text = std::fs::read_to_string(path).map_err(|source| MissionError::Io {
            file: path.to_path_buf(),
            source,
        })?;
        Self::from_toml_str(&text, path)
    }
}
