//! The workspace's architecture rules (ARCHITECTURE.md), checked on the sources: who may import whom between
//! crates, no module import circle inside a crate, no source file over 800 lines.
//!
//! Module graph: each source file is a module (`src/a/b.rs` and `src/a/b/mod.rs` are `a::b`); its `use`
//! declarations of `crate::…`, `super::…` and `self::…` paths (brace groups expanded) are edges to the longest
//! module prefix of each path. Re-exports (`pub use`, `pub(crate) use`) and anything after the first
//! `#[cfg(test)]` are not edges: a façade re-exporting its children and unit tests reaching up are not
//! dependencies of the code.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("workspace root")
        .to_path_buf()
}

/// Every crate folder of the workspace (folders with a Cargo.toml holding a [package]).
fn crates() -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![root()];
    while let Some(d) = stack.pop() {
        let Ok(rd) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in rd.flatten() {
            let p = e.path();
            let name = e.file_name().to_string_lossy().to_string();
            if p.is_dir() && !name.starts_with('.') && name != "target" && name != "results" {
                stack.push(p);
            } else if name == "Cargo.toml"
                && std::fs::read_to_string(&p).is_ok_and(|t| t.contains("[package]"))
            {
                out.push(d.clone());
            }
        }
    }
    out.sort();
    out
}

fn rs_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return;
    };
    for e in rd.flatten() {
        let p = e.path();
        if p.is_dir() {
            // A nested crate is checked on its own.
            if !p.join("Cargo.toml").exists() && p.file_name().is_some_and(|n| n != "target") {
                rs_files(&p, out);
            }
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// Dependencies (normal, dev and build) a crate's Cargo.toml lists.
fn dependencies(krate: &Path) -> BTreeSet<String> {
    let text = std::fs::read_to_string(krate.join("Cargo.toml")).unwrap();
    let mut out = BTreeSet::new();
    let mut in_deps = false;
    for line in text.lines() {
        let l = line.trim();
        if l.starts_with('[') {
            in_deps = l.ends_with("dependencies]");
            continue;
        }
        if in_deps {
            if let Some((k, _)) = l.split_once('=') {
                let k = k.trim().trim_end_matches(".workspace").to_string();
                if !k.is_empty() && !k.starts_with('#') {
                    out.insert(k);
                }
            }
        }
    }
    out
}

fn package_name(krate: &Path) -> String {
    let text = std::fs::read_to_string(krate.join("Cargo.toml")).unwrap();
    text.lines()
        .find_map(|l| {
            l.trim()
                .strip_prefix("name = \"")
                .and_then(|r| r.strip_suffix('"'))
        })
        .unwrap_or_default()
        .to_string()
}

#[test]
fn crate_imports_follow_the_contract() {
    let by_name: BTreeMap<String, PathBuf> = crates()
        .into_iter()
        .map(|c| (package_name(&c), c))
        .collect();
    let deps = |n: &str| dependencies(&by_name[n]);
    for bad in [
        "toml",
        "toml_edit",
        "clap",
        "nalgebra",
        "tracing-subscriber",
        "trajectory",
        "job",
        "ctrlc",
    ] {
        assert!(
            !deps("ipc-types").contains(bad),
            "ipc-types (the wire contract) must not depend on {bad}"
        );
    }
    for peer in ["robot-proc", "cutter-proc"] {
        assert!(
            !deps("optimiser-proc").contains(peer),
            "optimiser-proc must not link {peer}: what it needs of a peer comes over the contract"
        );
    }
    assert!(
        !deps("robot-proc").contains("cutter-proc") && !deps("cutter-proc").contains("robot-proc")
    );
    for ours in ["robot-proc", "cutter-proc", "optimiser-proc"] {
        assert!(
            !deps("job").contains(ours) && !deps("trajectory").contains(ours),
            "job and trajectory must not depend on a process crate ({ours})"
        );
    }
    assert!(
        !deps("trajectory").contains("job"),
        "one direction between job and trajectory: job imports trajectory"
    );
}

/// Module path of a source file of a crate whose source folder is `src`.
fn module_of(src: &Path, file: &Path) -> Vec<String> {
    let rel = file.strip_prefix(src).unwrap();
    let mut parts: Vec<String> = rel
        .components()
        .map(|c| c.as_os_str().to_string_lossy().to_string())
        .collect();
    let last = parts.pop().unwrap();
    let stem = last.trim_end_matches(".rs");
    if !matches!(stem, "mod" | "lib" | "main") {
        parts.push(stem.to_string());
    }
    parts
}

/// Expand a use tree (`a::{b, c::{d, e}}`, whitespace removed) into its paths.
fn expand(tree: &str) -> Vec<String> {
    let Some(open) = tree.find('{') else {
        return vec![tree.to_string()];
    };
    let prefix = &tree[..open];
    let inner = &tree[open + 1..tree.rfind('}').unwrap_or(tree.len())];
    let mut parts = Vec::new();
    let (mut depth, mut start) = (0, 0);
    for (i, ch) in inner.char_indices() {
        match ch {
            '{' => depth += 1,
            '}' => depth -= 1,
            ',' if depth == 0 => {
                parts.push(&inner[start..i]);
                start = i + 1;
            }
            _ => {}
        }
    }
    parts.push(&inner[start..]);
    parts
        .into_iter()
        .filter(|p| !p.is_empty())
        .flat_map(|p| expand(p).into_iter().map(move |q| format!("{prefix}{q}")))
        .collect()
}

/// The `use` declarations of a file that are dependencies (not re-exports), before any `#[cfg(test)]`.
fn uses(text: &str) -> Vec<String> {
    let code = text.split("#[cfg(test)]").next().unwrap_or("");
    let mut out = Vec::new();
    let mut rest = code;
    while let Some(i) = rest.find("use ") {
        let before = &rest[..i];
        let line_start = before.rfind('\n').map_or(0, |k| k + 1);
        let head = before[line_start..].trim();
        let word_start = i == 0 || !rest.as_bytes()[i - 1].is_ascii_alphanumeric();
        if !(head.is_empty() && word_start) {
            rest = &rest[i + 4..];
            continue;
        }
        let Some(end) = rest[i..].find(';') else {
            break;
        };
        let decl = &rest[i + 4..i + end];
        out.extend(expand(&decl.split_whitespace().collect::<String>()));
        rest = &rest[i + end..];
    }
    out
}

/// Modules of one crate's source folder and the edges between them.
fn module_graph(src: &Path) -> BTreeMap<Vec<String>, BTreeSet<Vec<String>>> {
    let mut files = Vec::new();
    rs_files(src, &mut files);
    let modules: BTreeSet<Vec<String>> = files.iter().map(|f| module_of(src, f)).collect();
    let mut graph = BTreeMap::new();
    for f in &files {
        let m = module_of(src, f);
        let text = std::fs::read_to_string(f).unwrap();
        let mut edges = BTreeSet::new();
        for u in uses(&text) {
            let mut segs: Vec<&str> = u.split("::").collect();
            let mut base: Vec<String> = match segs.first() {
                Some(&"crate") => Vec::new(),
                Some(&"super") => {
                    let mut b = m.clone();
                    // The module path already names a mod.rs folder module by its folder: `super` is its parent.
                    while segs.first() == Some(&"super") {
                        b.pop();
                        segs.remove(0);
                    }
                    segs.insert(0, "crate");
                    b
                }
                Some(&"self") => {
                    segs[0] = "crate";
                    m.clone()
                }
                _ => continue,
            };
            for s in &segs[1..] {
                let mut next = base.clone();
                next.push(s.to_string());
                if modules.contains(&next) {
                    base = next;
                } else {
                    break;
                }
            }
            if base != m && !m.starts_with(&base) {
                edges.insert(base);
            }
        }
        graph.entry(m).or_insert_with(BTreeSet::new).extend(edges);
    }
    graph
}

/// A circle of the graph, if any (depth-first search with colours).
fn find_circle(g: &BTreeMap<Vec<String>, BTreeSet<Vec<String>>>) -> Option<Vec<Vec<String>>> {
    fn visit(
        n: &Vec<String>,
        g: &BTreeMap<Vec<String>, BTreeSet<Vec<String>>>,
        state: &mut BTreeMap<Vec<String>, u8>,
        stack: &mut Vec<Vec<String>>,
    ) -> Option<Vec<Vec<String>>> {
        state.insert(n.clone(), 1);
        stack.push(n.clone());
        for m in g.get(n).into_iter().flatten() {
            match state.get(m).copied().unwrap_or(0) {
                1 => {
                    let i = stack.iter().position(|x| x == m).unwrap_or(0);
                    let mut c = stack[i..].to_vec();
                    c.push(m.clone());
                    return Some(c);
                }
                0 => {
                    if let Some(c) = visit(m, g, state, stack) {
                        return Some(c);
                    }
                }
                _ => {}
            }
        }
        stack.pop();
        state.insert(n.clone(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for n in g.keys() {
        if state.get(n).copied().unwrap_or(0) == 0 {
            if let Some(c) = visit(n, g, &mut state, &mut Vec::new()) {
                return Some(c);
            }
        }
    }
    None
}

#[test]
fn no_module_import_circle() {
    for krate in crates() {
        let g = module_graph(&krate.join("src"));
        if let Some(c) = find_circle(&g) {
            let names: Vec<String> = c
                .iter()
                .map(|m| format!("crate::{}", m.join("::")))
                .collect();
            panic!(
                "module import circle in {}: {}",
                krate.display(),
                names.join(" → ")
            );
        }
    }
}

#[test]
fn circle_detection_finds_a_planted_circle() {
    // The checker itself: a two-module circle through a brace group and `super`, and a re-export that is not one.
    let dir = std::env::temp_dir().join(format!("structure-{}", std::process::id()));
    let src = dir.join("src");
    std::fs::create_dir_all(src.join("a")).unwrap();
    std::fs::write(
        src.join("lib.rs"),
        "pub mod a;\npub mod b;\npub use a::X;\n",
    )
    .unwrap();
    std::fs::write(
        src.join("a/mod.rs"),
        "mod c;\nuse crate::{b::{Y}, a::c::Z};\n",
    )
    .unwrap();
    std::fs::write(src.join("a/c.rs"), "use super::super::b::Y;\n").unwrap();
    std::fs::write(src.join("b.rs"), "pub use crate::a::X;\n").unwrap();
    let g = module_graph(&src);
    assert_eq!(find_circle(&g), None, "{g:?}");
    std::fs::write(src.join("b.rs"), "use crate::a::c::Z;\n").unwrap();
    let g = module_graph(&src);
    let c = find_circle(&g).expect("a → b → a::c is no circle, but a::c → b → a::c is");
    assert!(c.contains(&vec!["b".to_string()]), "{c:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn no_source_file_over_800_lines() {
    let mut long = Vec::new();
    for krate in crates() {
        let mut files = Vec::new();
        rs_files(&krate, &mut files);
        for f in files {
            let n = std::fs::read_to_string(&f).unwrap().lines().count();
            if n > 800 {
                long.push(format!("{} ({n} lines)", f.display()));
            }
        }
    }
    assert!(long.is_empty(), "split by concept: {long:?}");
}
