//! `manifest.json` — the files one run of the workflow wrote into its results folder (itself included), so that
//! the next run into the same folder removes them first: a results folder holds one run's files only, and files
//! the tool did not write (a user's own) are never touched.

use std::collections::BTreeSet;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::record::write_file;

/// File name of the manifest in the results folder.
pub const MANIFEST: &str = "manifest.json";

#[derive(Debug, Serialize, Deserialize)]
struct Manifest {
    /// File names (in the results folder) written by the run, sorted.
    files: Vec<String>,
}

/// A plain file name (no folder part, not `.`/`..`): only such names of a manifest are removed.
fn plain(name: &str) -> bool {
    !name.is_empty() && name != "." && name != ".." && !name.contains('/') && !name.contains('\\')
}

/// Remove the files a previous run listed in `out`'s manifest (and the manifest). Best effort: a missing or
/// unreadable manifest removes nothing.
pub fn remove_previous(out: &Path) {
    let Ok(text) = std::fs::read_to_string(out.join(MANIFEST)) else {
        return;
    };
    let Ok(m) = serde_json::from_str::<Manifest>(&text) else {
        return;
    };
    for name in m.files.iter().filter(|n| plain(n)) {
        let p = out.join(name);
        if p.symlink_metadata().is_ok_and(|md| md.is_file()) {
            let _ = std::fs::remove_file(&p);
        }
    }
    let _ = std::fs::remove_file(out.join(MANIFEST));
}

/// Write `out`'s manifest listing `files` and the manifest itself.
pub fn write(out: &Path, files: &BTreeSet<String>) -> std::io::Result<()> {
    let mut all = files.clone();
    all.insert(MANIFEST.to_string());
    let m = Manifest {
        files: all.into_iter().collect(),
    };
    let text = serde_json::to_string_pretty(&m).map_err(std::io::Error::other)?;
    write_file(&out.join(MANIFEST), &text)
}
