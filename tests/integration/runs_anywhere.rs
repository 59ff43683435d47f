//! The binary runs from any directory: the bundled parameters and missions
//! stand in for `params/` and `missions/` paths that are not there, and a
//! file that exists nowhere is an error that names it once.

use std::process::Command;

fn coreg_in(dir: &std::path::Path, args: &[&str]) -> (bool, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_coreg"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run coreg");
    let text =
        String::from_utf8_lossy(&out.stdout).to_string() + &String::from_utf8_lossy(&out.stderr);
    (out.status.success(), text)
}

#[test]
fn fly_uses_bundled_files_outside_the_repository_and_names_a_missing_one_once() {
    let dir = std::env::temp_dir().join(format!("coreg-anywhere-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (ok, text) = coreg_in(&dir, &["fly", "missions/step.toml", "--json", "out.json"]);
    assert!(ok, "fly missions/step.toml from {}:\n{text}", dir.display());
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("out.json")).unwrap()).unwrap();
    assert!(json.is_object(), "{json}");
    let (ok, text) = coreg_in(&dir, &["fly", "nope.toml"]);
    assert!(!ok, "fly nope.toml should fail:\n{text}");
    assert_eq!(text.matches("nope.toml").count(), 1, "named once:\n{text}");
    assert!(!text.contains("panicked"), "{text}");
    let _ = std::fs::remove_dir_all(&dir); // best-effort cleanup of a temp dir
}
