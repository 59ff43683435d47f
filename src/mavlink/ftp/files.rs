//! The read-only, in-memory file system the FTP server serves: a map from
//! path to bytes, with directories implied by the paths (as `mftp://`
//! URIs name them: `etc/extras/component_general.json`). Paths are
//! compared after [`normalize`], so `/etc/extras/`, `etc//extras` and
//! `./etc/extras` are one directory.

use std::collections::BTreeMap;
use std::sync::Arc;

/// One directory entry as a listing sends it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Entry {
    /// A file and its size in bytes.
    File(String, u32),
    /// A sub-directory.
    Dir(String),
}

impl Entry {
    /// The entry as MAVLink FTP's ListDirectory encodes it (PX4
    /// `_workList`): `F<name>\t<size>` or `D<name>`, then a NUL.
    pub fn encode(&self) -> Vec<u8> {
        let mut out = match self {
            Entry::File(name, size) => format!("F{name}\t{size}").into_bytes(),
            Entry::Dir(name) => format!("D{name}").into_bytes(),
        };
        out.push(0);
        out
    }
}

/// A read-only tree of files.
#[derive(Clone, Debug, Default)]
pub struct FileTree {
    files: BTreeMap<String, Arc<[u8]>>,
}

/// `path` without leading, trailing or doubled slashes and `.` parts; None
/// for a path that climbs (`..`), which names nothing here.
pub fn normalize(path: &str) -> Option<String> {
    let mut parts = Vec::new();
    for part in path.split('/') {
        match part {
            "" | "." => {}
            ".." => return None,
            p => parts.push(p),
        }
    }
    Some(parts.join("/"))
}

impl FileTree {
    /// An empty tree (its root lists as empty).
    pub fn new() -> Self {
        Self::default()
    }

    /// The tree with `bytes` at `path` (replacing a file there). A path
    /// that does not normalise, or names the root, is ignored.
    pub fn with_file(mut self, path: &str, bytes: impl Into<Arc<[u8]>>) -> Self {
        if let Some(p) = normalize(path).filter(|p| !p.is_empty()) {
            self.files.insert(p, bytes.into());
        }
        self
    }

    /// The file at `path`, if there is one.
    pub fn file(&self, path: &str) -> Option<Arc<[u8]>> {
        self.files.get(&normalize(path)?).cloned()
    }

    /// Whether `path` is a directory: the root, or a proper prefix of a
    /// file's path.
    pub fn is_dir(&self, path: &str) -> bool {
        match normalize(path) {
            Some(p) if p.is_empty() => true,
            Some(p) => {
                let prefix = format!("{p}/");
                self.files.keys().any(|k| k.starts_with(&prefix))
            }
            None => false,
        }
    }

    /// The entries directly in directory `path`, sub-directories first,
    /// each group sorted by name; None when `path` is not a directory.
    pub fn list(&self, path: &str) -> Option<Vec<Entry>> {
        if !self.is_dir(path) {
            return None;
        }
        let dir = normalize(path)?;
        let prefix = if dir.is_empty() {
            String::new()
        } else {
            format!("{dir}/")
        };
        let mut dirs = std::collections::BTreeSet::new();
        let mut files = Vec::new();
        for (key, bytes) in self.files.range(prefix.clone()..) {
            let Some(rest) = key.strip_prefix(&prefix) else {
                break;
            };
            match rest.split_once('/') {
                Some((sub, _)) => {
                    dirs.insert(sub.to_string());
                }
                None => files.push(Entry::File(
                    rest.to_string(),
                    u32::try_from(bytes.len()).unwrap_or(u32::MAX),
                )),
            }
        }
        Some(dirs.into_iter().map(Entry::Dir).chain(files).collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tree() -> FileTree {
        FileTree::new()
            .with_file("etc/extras/b.json", b"bb".to_vec())
            .with_file("/etc/extras/a.json", b"a".to_vec())
            .with_file("etc/top.txt", b"top".to_vec())
            .with_file("etc/extras/deep/x", b"".to_vec())
            .with_file("etc-other/y", b"y".to_vec())
    }

    #[test]
    fn paths_normalise() {
        assert_eq!(
            normalize("/etc//extras/./a.json").as_deref(),
            Some("etc/extras/a.json")
        );
        assert_eq!(normalize("/").as_deref(), Some(""));
        assert_eq!(normalize("etc/../secret"), None);
        let t = tree();
        assert_eq!(t.file("./etc/extras/a.json").as_deref(), Some(&b"a"[..]));
        assert!(t.file("etc/extras").is_none(), "a directory is not a file");
        assert!(t.file("etc/extras/../top.txt").is_none());
    }

    #[test]
    fn listings_name_direct_children_only() {
        let t = tree();
        assert_eq!(
            t.list("/etc/extras/").expect("a directory"),
            vec![
                Entry::Dir("deep".into()),
                Entry::File("a.json".into(), 1),
                Entry::File("b.json".into(), 2),
            ]
        );
        // "etc-other" shares the prefix "etc" but is not inside etc/.
        assert_eq!(
            t.list("etc").expect("a directory"),
            vec![
                Entry::Dir("extras".into()),
                Entry::File("top.txt".into(), 3)
            ]
        );
        assert_eq!(
            t.list("").expect("the root"),
            vec![Entry::Dir("etc".into()), Entry::Dir("etc-other".into())]
        );
        assert!(t.list("etc/top.txt").is_none(), "a file is not a directory");
        assert!(t.list("nothing").is_none());
        assert_eq!(FileTree::new().list("/"), Some(vec![]));
    }

    #[test]
    fn entries_encode_as_px4_lists_them() {
        assert_eq!(
            Entry::File("a.json".into(), 1234).encode(),
            b"Fa.json\t1234\0"
        );
        assert_eq!(Entry::Dir("extras".into()).encode(), b"Dextras\0");
    }
}
