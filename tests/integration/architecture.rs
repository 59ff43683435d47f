//! The layers, enforced: every top-level module of `src/` names the crate
//! modules and the external crates it may use, and a token-level scan of the
//! code (comments, strings and char literals removed) checks every path
//! against that allowlist.
//!
//! The core (`model`, `sim`, `control`, `guidance`, `metrics`, `autopilot`)
//! stays pure: no networking, no telemetry SDK, no clocks, no threads, no
//! file I/O, and no dependency on the shell. The shell is layered too:
//! `telemetry` and `plot` are faces that know nothing of the reproductions
//! (`experiments`), and only the CLI sits above everything.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Standard-library modules that do I/O or read clocks: recorded as
/// dependencies (`std::fs` ...) so that the core can be denied them.
/// (`std::io` is not among them: the core's error types carry `std::io::Error`
/// from the shell's loaders without doing any I/O.)
const STD_IO: [&str; 6] = ["fs", "net", "thread", "time", "process", "env"];

const CORE: [&str; 9] = [
    "model",
    "sim",
    "control",
    "guidance",
    "metrics",
    "autopilot",
    "stochastic",
    "sensors",
    "estimation",
];

/// What each top-level module may use: `crate::` modules (bare names),
/// external crates (`ext:NAME`) and I/O parts of std (`std::NAME`).
/// `cli` is the binary (`src/main.rs`, `src/cli/`), which reaches the library
/// as `coreg::`.
fn allowlist() -> BTreeMap<&'static str, Vec<&'static str>> {
    // Pure crates any module may use; proptest and serde_json appear in
    // tests (property tests, JSON fixtures).
    let ext_math = [
        "ext:nalgebra",
        "ext:serde",
        "ext:serde_json",
        "ext:thiserror",
        "ext:proptest",
    ];
    let mut rules: BTreeMap<&'static str, Vec<&'static str>> = BTreeMap::new();
    // ---- core: pure, deterministic ----
    // The params file carries the sensor settings; the wind model draws its
    // turbulence from `stochastic`.
    rules.insert(
        "model",
        [&ext_math[..], &["ext:toml", "sensors", "stochastic"]].concat(),
    );
    // The engine drives a `guidance::Reference` through the `Controller`.
    // With sensors on, the engine feeds the estimator between control instants.
    rules.insert(
        "sim",
        [
            &ext_math[..],
            &["model", "guidance", "sensors", "estimation"],
        ]
        .concat(),
    );
    // The control laws implement `sim::Controller` and read the reference.
    rules.insert(
        "control",
        [&ext_math[..], &["model", "sim", "guidance"]].concat(),
    );
    // A mission file's `[sensors]` table.
    rules.insert(
        "guidance",
        [&ext_math[..], &["model", "control", "sensors", "ext:toml"]].concat(),
    );
    rules.insert(
        "metrics",
        [&ext_math[..], &["model", "sim", "control", "guidance"]].concat(),
    );
    rules.insert(
        "autopilot",
        [&ext_math[..], &["model", "sim", "control", "guidance"]].concat(),
    );
    // Seeded random streams (the only core module that may use an RNG).
    rules.insert("stochastic", [&ext_math[..], &["ext:rand_chacha"]].concat());
    // Sensor models read the plant and draw their noise from `stochastic`.
    rules.insert(
        "sensors",
        [&ext_math[..], &["model", "stochastic"]].concat(),
    );
    // The estimator predicts with the plant and its hover model.
    rules.insert(
        "estimation",
        [&ext_math[..], &["model", "control", "sensors"]].concat(),
    );
    // ---- shell ----
    let core = CORE;
    let std_io = [
        "std::fs",
        "std::net",
        "std::thread",
        "std::time",
        "std::process",
        "std::env",
    ];
    // The shell reports through `tracing` (levels, RUST_LOG); the core
    // prints nothing, so it may not.
    let shell = |own: &[&'static str]| -> Vec<&'static str> {
        [&core[..], &ext_math[..], &std_io[..], &["ext:tracing"], own].concat()
    };
    rules.insert("files", shell(&["ext:toml", "ext:anyhow"]));
    // The operating-system calls (signals, getrusage), written once; the
    // only shell module that may use libc or signal-hook.
    rules.insert("os", shell(&["ext:libc", "ext:signal_hook"]));
    // Figures: a plotting library that knows nothing of the chapters.
    rules.insert("plot", shell(&["ext:plotters", "ext:anyhow"]));
    rules.insert("mavlink", shell(&["ext:mavlink", "ext:toml", "ext:tokio"]));
    // The Rerun face implements the daemon's observer trait; it never sees
    // the reproductions.
    rules.insert(
        "telemetry",
        shell(&["daemon", "os", "ext:rerun", "ext:clap"]),
    );
    rules.insert(
        "daemon",
        shell(&["mavlink", "os", "ext:mavlink", "ext:anyhow", "ext:tokio"]),
    );
    rules.insert(
        "experiments",
        shell(&[
            "files",
            "plot",
            "telemetry",
            "os",
            "ext:anyhow",
            "ext:plotters",
            "ext:indicatif",
            "ext:rayon",
        ]),
    );
    // The Python package's native module (feature `python`): a face on the
    // shell's flights, as the CLI is.
    rules.insert(
        "python",
        shell(&["files", "experiments", "ext:pyo3", "ext:anyhow", "ext:toml"]),
    );
    rules.insert(
        "cli",
        shell(&[
            "files",
            "plot",
            "mavlink",
            "daemon",
            "telemetry",
            "experiments",
            "os",
            "ext:clap",
            "ext:anyhow",
            "ext:toml",
            "ext:indicatif",
            "ext:mavlink",
            "ext:tracing_subscriber",
        ]),
    );
    rules
}

/// Replace comments, string literals (plain, raw, byte) and char literals by
/// spaces, keeping newlines so that line numbers still point at the source.
/// Lifetimes (`'a`) are kept: they are not literals.
fn strip(src: &str) -> String {
    let b: Vec<char> = src.chars().collect();
    let mut out = String::with_capacity(src.len());
    let blank = |out: &mut String, c: char| out.push(if c == '\n' { '\n' } else { ' ' });
    let mut i = 0;
    while i < b.len() {
        let c = b[i];
        let next = b.get(i + 1).copied();
        if c == '/' && next == Some('/') {
            while i < b.len() && b[i] != '\n' {
                i += 1;
            }
        } else if c == '/' && next == Some('*') {
            // Block comments nest in Rust.
            let mut depth = 0;
            while i < b.len() {
                if b[i] == '/' && b.get(i + 1) == Some(&'*') {
                    depth += 1;
                    out.push_str("  ");
                    i += 2;
                } else if b[i] == '*' && b.get(i + 1) == Some(&'/') {
                    depth -= 1;
                    out.push_str("  ");
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    blank(&mut out, b[i]);
                    i += 1;
                }
            }
        } else if (c == 'r' || (c == 'b' && next == Some('r')))
            && !prev_is_ident(&b, i)
            && raw_string_start(&b, i + usize::from(c == 'b') + 1).is_some()
        {
            let start = i + usize::from(c == 'b') + 1;
            let hashes = raw_string_start(&b, start).unwrap_or(0);
            // Skip r, #..#, and the opening quote.
            i = start + hashes + 1;
            out.push(' ');
            loop {
                if i >= b.len() {
                    break;
                }
                if b[i] == '"' && (0..hashes).all(|k| b.get(i + 1 + k) == Some(&'#')) {
                    i += 1 + hashes;
                    break;
                }
                blank(&mut out, b[i]);
                i += 1;
            }
        } else if c == '"' {
            out.push(' ');
            i += 1;
            while i < b.len() && b[i] != '"' {
                if b[i] == '\\' {
                    blank(&mut out, b[i]);
                    i += 1;
                }
                if i < b.len() {
                    blank(&mut out, b[i]);
                    i += 1;
                }
            }
            i += 1;
        } else if c == '\'' {
            // A char literal is 'x' or '\...'; anything else is a lifetime.
            let escaped = next == Some('\\');
            let closes = if escaped {
                (i + 3..b.len().min(i + 12)).find(|&k| b[k] == '\'')
            } else if b.get(i + 2) == Some(&'\'') {
                Some(i + 2)
            } else {
                None
            };
            match closes {
                Some(end) => {
                    (i..=end).for_each(|_| out.push(' '));
                    i = end + 1;
                }
                None => {
                    out.push(c);
                    i += 1;
                }
            }
        } else {
            out.push(c);
            i += 1;
        }
    }
    out
}

fn prev_is_ident(b: &[char], i: usize) -> bool {
    i > 0 && (b[i - 1].is_alphanumeric() || b[i - 1] == '_')
}

/// At `b[i]`: `#`* then `"` starts a raw string; returns the count of `#`.
fn raw_string_start(b: &[char], i: usize) -> Option<usize> {
    let hashes = b[i.min(b.len())..]
        .iter()
        .take_while(|&&c| c == '#')
        .count();
    (b.get(i + hashes) == Some(&'"')).then_some(hashes)
}

#[derive(Debug, Clone, PartialEq)]
enum Tok {
    Ident(String),
    PathSep,
    Open,
    Close,
    Comma,
    Other,
}

fn tokens(code: &str) -> Vec<(usize, Tok)> {
    let b: Vec<char> = code.chars().collect();
    let mut out = Vec::new();
    let mut line = 1;
    let mut i = 0;
    while i < b.len() {
        let c = b[i];
        if c == '\n' {
            line += 1;
            i += 1;
        } else if c.is_whitespace() {
            i += 1;
        } else if c.is_alphabetic() || c == '_' {
            let start = i;
            while i < b.len() && (b[i].is_alphanumeric() || b[i] == '_') {
                i += 1;
            }
            let word: String = b[start..i].iter().collect();
            // A raw identifier `r#name` is the identifier `name`.
            out.push((line, Tok::Ident(word)));
        } else if c == ':' && b.get(i + 1) == Some(&':') {
            out.push((line, Tok::PathSep));
            i += 2;
        } else {
            out.push((
                line,
                match c {
                    '{' => Tok::Open,
                    '}' => Tok::Close,
                    ',' => Tok::Comma,
                    _ => Tok::Other,
                },
            ));
            i += 1;
        }
    }
    out
}

/// The dependencies one file's code names, with line numbers: `crate::X`
/// (or `coreg::X` in the binary) as `X`, an external crate as `ext:NAME`,
/// and an I/O part of std as `std::NAME`. A `use` group after the root
/// (`crate::{a, b::c}`) names each of its heads.
fn dependencies(code: &str, externals: &BTreeSet<String>) -> Vec<(usize, String)> {
    let toks = tokens(&strip(code));
    let ident = |k: usize| match toks.get(k) {
        Some((_, Tok::Ident(w))) => Some(w.as_str()),
        _ => None,
    };
    let is = |k: usize, t: &Tok| toks.get(k).map(|(_, x)| x) == Some(t);
    let mut deps = Vec::new();
    for k in 0..toks.len() {
        let Some(root) = ident(k) else { continue };
        if k > 0 && is(k - 1, &Tok::PathSep) {
            continue; // not the first segment
        }
        let line = toks[k].0;
        // `use rerun;` / `extern crate rerun;` name a crate without `::`.
        if !is(k + 1, &Tok::PathSep) {
            if externals.contains(root) && k > 0 && matches!(ident(k - 1), Some("use" | "crate")) {
                deps.push((line, format!("ext:{root}")));
            }
            continue;
        }
        // The heads after `root::`: one identifier or a `{...}` group.
        let mut heads = Vec::new();
        if let Some(h) = ident(k + 2) {
            heads.push(h.to_string());
        } else if is(k + 2, &Tok::Open) {
            let mut depth = 0;
            let mut expect_head = true;
            for (_, t) in &toks[k + 2..] {
                match t {
                    Tok::Open => {
                        depth += 1;
                        expect_head = depth == 1;
                    }
                    Tok::Close => {
                        depth -= 1;
                        if depth == 0 {
                            break;
                        }
                    }
                    Tok::Comma if depth == 1 => expect_head = true,
                    Tok::Ident(w) if depth == 1 && expect_head => {
                        heads.push(w.clone());
                        expect_head = false;
                    }
                    _ => {
                        if depth == 1 {
                            expect_head = false;
                        }
                    }
                }
            }
        }
        match root {
            "crate" | "coreg" => {
                for h in heads.into_iter().filter(|h| h != "self") {
                    deps.push((line, h));
                }
            }
            "std" | "core" | "alloc" => {
                for h in heads.into_iter().filter(|h| STD_IO.contains(&h.as_str())) {
                    deps.push((line, format!("std::{h}")));
                }
            }
            _ if externals.contains(root) => deps.push((line, format!("ext:{root}"))),
            _ => {}
        }
    }
    deps
}

/// The violations of one file of module `module`: `path:line: dep`.
fn check_file(
    module: &str,
    display: &str,
    code: &str,
    externals: &BTreeSet<String>,
    rules: &BTreeMap<&'static str, Vec<&'static str>>,
) -> Vec<String> {
    let allowed = rules
        .get(module)
        .unwrap_or_else(|| panic!("no layer rule for module `{module}` ({display})"));
    let mut reported = BTreeSet::new();
    dependencies(code, externals)
        .into_iter()
        .filter(|(_, dep)| dep != module && !allowed.contains(&dep.as_str()))
        // One line per forbidden dependency and file: its first use.
        .filter(|(_, dep)| reported.insert(dep.clone()))
        .map(|(line, dep)| {
            let shown = dep.strip_prefix("ext:").map_or_else(
                || {
                    if dep.starts_with("std::") {
                        dep.clone()
                    } else {
                        format!("crate::{dep}")
                    }
                },
                |e| format!("{e} (external crate)"),
            );
            format!("{display}:{line}: `{module}` may not use {shown}")
        })
        .collect()
}

/// External crate names, from `[dependencies]` and `[dev-dependencies]`.
fn external_crates() -> BTreeSet<String> {
    let manifest =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("Cargo.toml"))
            .expect("readable Cargo.toml");
    let mut names = BTreeSet::new();
    let mut in_deps = false;
    for line in manifest.lines() {
        let line = line.trim();
        if line.starts_with('[') {
            in_deps = matches!(line, "[dependencies]" | "[dev-dependencies]");
        } else if in_deps && !line.starts_with('#') {
            if let Some((name, _)) = line.split_once('=') {
                names.insert(name.trim().replace('-', "_"));
            }
        }
    }
    names
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).expect("readable source folder") {
        let path = entry.expect("directory entry").path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The top-level module a file of `src/` belongs to (`None` for `lib.rs`).
fn module_of(src: &Path, file: &Path) -> Option<String> {
    let rel = file.strip_prefix(src).ok()?;
    let first = rel.components().next()?.as_os_str().to_str()?;
    match first {
        "lib.rs" => None,
        "main.rs" => Some("cli".into()),
        f => Some(f.trim_end_matches(".rs").to_string()),
    }
}

#[test]
fn every_module_uses_only_what_its_layer_allows() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let externals = external_crates();
    assert!(externals.contains("rerun") && externals.contains("nalgebra"));
    let rules = allowlist();
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    files.sort();
    let mut seen = BTreeSet::new();
    let mut violations = Vec::new();
    for file in &files {
        let Some(module) = module_of(&src, file) else {
            continue;
        };
        let code = std::fs::read_to_string(file).expect("readable source file");
        let shown = file
            .strip_prefix(&src)
            .unwrap_or(file)
            .display()
            .to_string();
        violations.extend(check_file(&module, &shown, &code, &externals, &rules));
        seen.insert(module);
    }
    for module in CORE {
        assert!(seen.contains(module), "core module `{module}` is missing");
    }
    assert!(files.len() >= 60, "only {} source files found", files.len());
    assert!(
        violations.is_empty(),
        "imports that cross the layers:\n{}",
        violations.join("\n")
    );
}

#[test]
fn core_may_not_use_the_shell_io_or_clocks() {
    let rules = allowlist();
    for module in CORE {
        let allowed = &rules[module];
        for bad in [
            "experiments",
            "files",
            "telemetry",
            "mavlink",
            "daemon",
            "plot",
            "ext:rerun",
            "ext:mavlink",
            "ext:plotters",
            "ext:anyhow",
            "std::fs",
            "std::net",
            "std::thread",
            "std::time",
        ] {
            assert!(!allowed.contains(&bad), "core `{module}` allows {bad}");
        }
    }
    for face in ["telemetry", "plot"] {
        assert!(
            !rules[face].contains(&"experiments"),
            "{face} allows experiments"
        );
    }
}

/// The checker itself: a forbidden import counts once; the same text in a
/// comment, a doc comment, a string, a raw string or next to char literals
/// and lifetimes does not.
#[test]
fn the_checker_flags_a_forbidden_import_and_nothing_in_comments_or_strings() {
    let externals: BTreeSet<String> = ["rerun", "nalgebra", "plotters"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let rules = allowlist();
    let source = r####"
//! use crate::experiments::flight;
// use crate::experiments::runner::FlightObserver;
/* use crate::experiments::x; /* nested */ use crate::experiments::y; */
use crate::model::Params;
use crate::{sim::Sample, experiments::flight::FlightSettings};
const A: &str = "crate::experiments::flight";
const B: &str = r#"use crate::experiments::" still raw "#;
const C: char = '"';
const D: char = '\'';
fn f<'a>(x: &'a str) -> &'a str { let _ = 'x'; x }
const E: &str = "escaped \" crate::experiments \\";
fn g() { let _ = rerun::RecordingStream::disabled(); std::thread::yield_now(); }
"####;
    let violations = check_file("telemetry", "synthetic.rs", source, &externals, &rules);
    assert_eq!(
        violations,
        vec!["synthetic.rs:6: `telemetry` may not use crate::experiments".to_string()],
        "stripped code:\n{}",
        strip(source)
    );
    // The same source as core code: rerun and std::thread are flagged too.
    let core = check_file("model", "synthetic.rs", source, &externals, &rules);
    assert_eq!(core.len(), 4, "{core:#?}");
    assert!(core.iter().any(|v| v.contains("rerun (external crate)")));
    assert!(core.iter().any(|v| v.contains("std::thread")));
    assert!(core.iter().any(|v| v.ends_with("crate::sim")));
}
