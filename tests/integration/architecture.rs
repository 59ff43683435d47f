//! The core stays pure: no networking, no async runtime, no telemetry SDK, no
//! clocks, no file I/O, and no dependency on the shell modules.

use std::path::Path;

const CORE: [&str; 6] = [
    "model",
    "sim",
    "control",
    "guidance",
    "metrics",
    "autopilot",
];
const FORBIDDEN: [&str; 14] = [
    "tokio",
    "mavlink",
    "rerun",
    "std::net",
    "UdpSocket",
    "TcpStream",
    "std::time",
    "Instant",
    "SystemTime",
    "std::fs",
    "std::thread",
    "crate::experiments",
    "crate::files",
    "crate::telemetry",
];

fn rust_files(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for entry in std::fs::read_dir(dir).expect("readable source folder") {
        let path = entry.expect("directory entry").path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

#[test]
fn core_modules_import_no_io_clock_or_network() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut checked = 0;
    let mut violations = Vec::new();
    for module in CORE {
        let mut files = Vec::new();
        let dir = src.join(module);
        assert!(
            dir.is_dir(),
            "core module folder {} is missing",
            dir.display()
        );
        rust_files(&dir, &mut files);
        for file in files {
            let text = std::fs::read_to_string(&file).expect("readable source file");
            for (n, line) in text.lines().enumerate() {
                let code = line.split("//").next().unwrap_or("");
                for word in FORBIDDEN {
                    if code.contains(word) {
                        violations.push(format!("{}:{}: {word}", file.display(), n + 1));
                    }
                }
            }
            checked += 1;
        }
    }
    assert!(checked >= 10, "only {checked} core files found");
    assert!(
        violations.is_empty(),
        "core imports shell things:\n{}",
        violations.join("\n")
    );
}
