//! The per-instance parameter state file (`<state-dir>/params.toml`), as PX4
//! keeps one per SITL instance: values set over MAVLink survive a restart.
//! Written atomically (temporary file, then rename).

use std::path::{Path, PathBuf};

/// The state file inside `dir`.
pub fn params_path(dir: &Path) -> PathBuf {
    dir.join("params.toml")
}

/// Read the state file, if it exists. A missing file is `Ok(None)`; an
/// unreadable one is an error naming the path.
pub fn read(dir: &Path) -> Result<Option<String>, String> {
    let p = params_path(dir);
    match std::fs::read_to_string(&p) {
        Ok(s) => Ok(Some(s)),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(format!("{}: {e}", p.display())),
    }
}

/// Write the state file (creating the directory).
pub fn write(dir: &Path, text: &str) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let p = params_path(dir);
    let tmp = dir.join("params.toml.tmp");
    std::fs::write(&tmp, text).map_err(|e| format!("{}: {e}", tmp.display()))?;
    std::fs::rename(&tmp, &p).map_err(|e| format!("{}: {e}", p.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_missing() {
        let dir = std::env::temp_dir().join(format!("coreg-state-test-{}", std::process::id()));
        // Best-effort cleanup of a scratch path (absent is fine).
        let _ = std::fs::remove_dir_all(&dir);
        assert_eq!(read(&dir), Ok(None));
        write(&dir, "[params]\nA = 1.0\n").unwrap();
        assert_eq!(read(&dir).unwrap().as_deref(), Some("[params]\nA = 1.0\n"));
        // Best-effort cleanup of a scratch path (absent is fine).
        let _ = std::fs::remove_dir_all(&dir);
    }
}
