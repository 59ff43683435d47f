//! The per-instance parameter state file (`<state-dir>/params.toml`), as PX4
//! keeps one per SITL instance: values set over MAVLink survive a restart.
//! Written atomically (temporary file, then rename).

use std::path::{Path, PathBuf};

/// A state file (or its directory) that cannot be read or written: the
/// path and the system's reason.
#[derive(Debug, thiserror::Error)]
#[error("{}: {source}", path.display())]
pub struct StateFileError {
    /// The file or directory.
    pub path: PathBuf,
    /// What the system said.
    #[source]
    pub source: std::io::Error,
}

fn at(path: &Path) -> impl FnOnce(std::io::Error) -> StateFileError + '_ {
    move |source| StateFileError {
        path: path.to_path_buf(),
        source,
    }
}

/// The state file inside `dir`.
pub fn params_path(dir: &Path) -> PathBuf {
    dir.join("params.toml")
}

/// Read the state file, if it exists. A missing file is `Ok(None)`; an
/// unreadable one is an error naming the path.
pub fn read(dir: &Path) -> Result<Option<String>, StateFileError> {
    let p = params_path(dir);
    match std::fs::read_to_string(&p) {
        Ok(s) => Ok(Some(s)),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(at(&p)(e)),
    }
}

/// Write the state file (creating the directory).
pub fn write(dir: &Path, text: &str) -> Result<(), StateFileError> {
    std::fs::create_dir_all(dir).map_err(at(dir))?;
    let p = params_path(dir);
    let tmp = dir.join("params.toml.tmp");
    std::fs::write(&tmp, text).map_err(at(&tmp))?;
    std::fs::rename(&tmp, &p).map_err(at(&p))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_missing() {
        let dir = std::env::temp_dir().join(format!("coreg-state-test-{}", std::process::id()));
        // Best-effort cleanup of a scratch path (absent is fine).
        let _ = std::fs::remove_dir_all(&dir);
        assert!(matches!(read(&dir), Ok(None)));
        write(&dir, "[params]\nA = 1.0\n").unwrap();
        assert_eq!(read(&dir).unwrap().as_deref(), Some("[params]\nA = 1.0\n"));
        // Best-effort cleanup of a scratch path (absent is fine).
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn an_unwritable_directory_is_named() {
        // A directory below a regular file cannot be created.
        let file = std::env::temp_dir().join(format!("coreg-state-file-{}", std::process::id()));
        std::fs::write(&file, "x").unwrap();
        let dir = file.join("sub");
        let e = write(&dir, "").unwrap_err();
        assert_eq!(e.path, dir);
        assert!(e.to_string().starts_with(&dir.display().to_string()), "{e}");
        // Best-effort cleanup of a scratch file (absent is fine).
        let _ = std::fs::remove_file(&file);
    }
}
