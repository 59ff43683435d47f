//! Loading parameter and mission files from disk (shell: the core only parses
//! text it is handed).
//!
//! The parameters and the missions of `params/` and `missions/` are compiled
//! in, so that commands run from any directory: a path written as in the
//! README (`params/hummingbird.toml`, `missions/step.toml`, `step.toml`,
//! `step`) that does not exist relative to the working directory is served
//! from the bundled copy. Any other missing file is an error naming it.

use crate::guidance::mission::{Mission, MissionError};
use crate::model::{Params, ParamsError};
use std::path::{Component, Path};

/// The files of `missions/`, by file name, as compiled in.
pub const BUNDLED_MISSIONS: &[(&str, &str)] = &[
    (
        "ch5_1_gentle_turn.plan",
        include_str!("../missions/ch5_1_gentle_turn.plan"),
    ),
    (
        "ch5_1_gentle_turn.toml",
        include_str!("../missions/ch5_1_gentle_turn.toml"),
    ),
    (
        "ch5_2_right_angles.plan",
        include_str!("../missions/ch5_2_right_angles.plan"),
    ),
    (
        "ch5_2_right_angles.toml",
        include_str!("../missions/ch5_2_right_angles.toml"),
    ),
    (
        "ch5_3_hairpin_climb.plan",
        include_str!("../missions/ch5_3_hairpin_climb.plan"),
    ),
    (
        "ch5_3_hairpin_climb.toml",
        include_str!("../missions/ch5_3_hairpin_climb.toml"),
    ),
    (
        "ch5_4_climbing_zigzag.plan",
        include_str!("../missions/ch5_4_climbing_zigzag.plan"),
    ),
    (
        "ch5_4_climbing_zigzag.toml",
        include_str!("../missions/ch5_4_climbing_zigzag.toml"),
    ),
    ("circle.toml", include_str!("../missions/circle.toml")),
    (
        "five_waypoint.plan",
        include_str!("../missions/five_waypoint.plan"),
    ),
    (
        "five_waypoint.toml",
        include_str!("../missions/five_waypoint.toml"),
    ),
    ("hover.toml", include_str!("../missions/hover.toml")),
    ("spiral.toml", include_str!("../missions/spiral.toml")),
    ("square.plan", include_str!("../missions/square.plan")),
    ("square.toml", include_str!("../missions/square.toml")),
    ("step.toml", include_str!("../missions/step.toml")),
];

/// The bundled file `path` stands for, when it is a relative path inside
/// `dir` (or a bare name) that does not exist here: the file name, with
/// `.toml` added when it has no extension.
fn bundled_name(path: &Path, dir: &str) -> Option<String> {
    if path.exists() {
        return None;
    }
    let mut parts = path.components();
    let name = match (parts.next(), parts.next(), parts.next()) {
        (Some(Component::Normal(n)), None, None) => n,
        (Some(Component::Normal(d)), Some(Component::Normal(n)), None) if d == dir => n,
        _ => return None,
    };
    let name = name.to_str()?;
    Some(if Path::new(name).extension().is_some() {
        name.to_string()
    } else {
        format!("{name}.toml")
    })
}

/// The compiled-in text of mission `path` (see the module doc), if any.
pub fn bundled_mission(path: &Path) -> Option<&'static str> {
    let name = bundled_name(path, "missions")?;
    BUNDLED_MISSIONS
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, text)| *text)
}

impl Params {
    /// Read, parse and validate a params file; `params/hummingbird.toml`
    /// (or `hummingbird.toml`) is the bundled copy when it is not here.
    pub fn load(path: &Path) -> Result<Self, ParamsError> {
        if bundled_name(path, "params").as_deref() == Some("hummingbird.toml") {
            return Ok(Params::hummingbird());
        }
        let text = std::fs::read_to_string(path).map_err(|source| ParamsError::Io {
            file: path.to_path_buf(),
            source,
        })?;
        Self::from_toml_str(&text, path)
    }
}

impl Mission {
    /// Read and validate a mission file; a bundled mission (see the module
    /// doc) when the path is not here.
    pub fn load(path: &Path) -> Result<Self, MissionError> {
        if let Some(text) = bundled_mission(path) {
            return Self::from_toml_str(text, path);
        }
        let text = std::fs::read_to_string(path).map_err(|source| MissionError::Io {
            file: path.to_path_buf(),
            source,
        })?;
        Self::from_toml_str(&text, path)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn readme_spellings_find_the_bundled_mission_and_others_do_not() {
        let step = include_str!("../missions/step.toml");
        for p in [
            "missions/__absent__/../step.toml",
            "nope.toml",
            "/missions/step.toml",
        ] {
            assert!(bundled_mission(Path::new(p)).is_none(), "{p}");
        }
        // Relative to a directory without missions/ these resolve to the
        // bundled copy; `missions/step.toml` exists here, so it is read.
        assert_eq!(
            bundled_name(Path::new("step"), "missions").as_deref(),
            Some("step.toml")
        );
        assert_eq!(bundled_name(Path::new("x/step.toml"), "missions"), None);
        assert_eq!(
            bundled_name(Path::new("missions/step.toml"), "missions"),
            None
        );
        assert_eq!(bundled_mission(Path::new("step")), Some(step));
        for (name, text) in BUNDLED_MISSIONS {
            if name.ends_with(".toml") {
                Mission::from_toml_str(text, Path::new(name))
                    .unwrap_or_else(|e| panic!("{name}: {e}"));
            }
        }
    }
}
