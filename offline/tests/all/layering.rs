//! The layering rule of `offline/src` (ARCHITECTURE.md): each stage folder uses only the stages
//! listed before it, and no file imports another in a circle. Checked on the source text: every
//! `crate::...` and `super::...` path outside comments and `#[cfg(test)]` modules is an edge of
//! the file graph.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The stages in order; a module may use its own folder and any stage of a lower layer.
const LAYERS: &[&[&str]] = &[
    &["character", "error", "progress"],
    &["codec"],
    &["import", "export", "encode"],
    &["geometry"],
    &["rig"],
    &["performer"],
    &["edit"],
    &["drive"],
    &["motion"],
    &["build"],
    // Tests and benches only (feature `fixtures`): may use any stage.
    &["fixtures"],
];

fn layer_of(stage: &str) -> Option<usize> {
    LAYERS.iter().position(|l| l.contains(&stage))
}

fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            sources(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The module path of a source file: `edit/stage.rs` -> `[edit, stage]`, `edit/mod.rs` -> `[edit]`.
fn module_of(src: &Path, file: &Path) -> Vec<String> {
    let rel = file.strip_prefix(src).unwrap().with_extension("");
    let mut parts: Vec<String> = rel.iter().map(|p| p.to_string_lossy().into_owned()).collect();
    if parts.last().is_some_and(|p| p == "mod") {
        parts.pop();
    }
    parts
}

/// The code of a file without comments and without its `#[cfg(test)]` modules.
fn code_of(text: &str) -> String {
    let body = text.split("#[cfg(test)]").next().unwrap_or("");
    body.lines()
        .map(|l| l.split("//").next().unwrap_or(""))
        .collect::<Vec<_>>()
        .join("\n")
}

/// The modules (known files) a file's code names, by the longest known prefix of each path.
fn references(code: &str, own: &[String], modules: &BTreeSet<Vec<String>>) -> BTreeSet<Vec<String>> {
    let mut found = BTreeSet::new();
    let ident = |c: char| c.is_alphanumeric() || c == '_';
    for (start, prefix) in [("crate::", None), ("super::", Some(()))] {
        let mut rest = code;
        while let Some(i) = rest.find(start) {
            let before = rest[..i].chars().last();
            rest = &rest[i + start.len()..];
            if before.is_some_and(ident) {
                continue;
            }
            let path: Vec<String> = rest
                .split("::")
                .map(|s| s.chars().take_while(|&c| ident(c)).collect::<String>())
                .take_while(|s| !s.is_empty())
                .collect();
            let mut full = match prefix {
                None => Vec::new(),
                // `super::` from `a/b.rs` is module `a`; from `a/mod.rs` it is the crate root.
                Some(()) => own[..own.len().saturating_sub(1)].to_vec(),
            };
            full.extend(path);
            while !full.is_empty() && !modules.contains(&full) {
                full.pop();
            }
            if !full.is_empty() && full != own {
                found.insert(full);
            }
        }
    }
    found
}

fn graph() -> BTreeMap<Vec<String>, BTreeSet<Vec<String>>> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    sources(&src, &mut files);
    // The binary's command line is not part of the library.
    files.retain(|f| !f.starts_with(src.join("cli")) && f != &src.join("main.rs") && f != &src.join("lib.rs"));
    let modules: BTreeSet<Vec<String>> = files.iter().map(|f| module_of(&src, f)).collect();
    files
        .iter()
        .map(|f| {
            let own = module_of(&src, f);
            let code = code_of(&std::fs::read_to_string(f).unwrap());
            let refs = references(&code, &own, &modules);
            (own, refs)
        })
        .collect()
}

#[test]
fn every_stage_uses_only_the_stages_before_it() {
    let graph = graph();
    assert!(graph.len() > 30, "found only {} modules", graph.len());
    let mut wrong = Vec::new();
    for (from, refs) in &graph {
        let from_layer = layer_of(&from[0]).unwrap_or_else(|| panic!("{from:?} is in no layer of LAYERS"));
        for to in refs {
            let to_layer = layer_of(&to[0]).unwrap_or_else(|| panic!("{to:?} is in no layer of LAYERS"));
            if from[0] != to[0] && to_layer >= from_layer {
                wrong.push(format!("{} uses {}", from.join("::"), to.join("::")));
            }
        }
    }
    assert!(wrong.is_empty(), "layering rule broken:\n{}", wrong.join("\n"));
}

#[test]
fn no_module_imports_another_in_a_circle() {
    let graph = graph();
    // Depth-first search with colours; a grey node reached again closes a cycle.
    fn visit<'a>(
        node: &'a Vec<String>,
        graph: &'a BTreeMap<Vec<String>, BTreeSet<Vec<String>>>,
        colour: &mut BTreeMap<&'a Vec<String>, u8>,
        stack: &mut Vec<&'a Vec<String>>,
    ) -> Option<String> {
        match colour.get(node) {
            Some(2) => return None,
            Some(1) => {
                let start = stack.iter().position(|n| *n == node).unwrap();
                let cycle: Vec<String> = stack[start..].iter().map(|n| n.join("::")).collect();
                return Some(format!("{} -> {}", cycle.join(" -> "), node.join("::")));
            }
            _ => {}
        }
        colour.insert(node, 1);
        stack.push(node);
        for next in graph.get(node).into_iter().flatten() {
            // A folder's mod.rs only declares its files; an edge to the folder is not a cycle.
            if node.starts_with(next) {
                continue;
            }
            if let Some(c) = visit(next, graph, colour, stack) {
                return Some(c);
            }
        }
        stack.pop();
        colour.insert(node, 2);
        None
    }
    let mut colour = BTreeMap::new();
    for node in graph.keys() {
        if let Some(cycle) = visit(node, &graph, &mut colour, &mut Vec::new()) {
            panic!("import cycle: {cycle}");
        }
    }
}

#[test]
fn the_library_returns_typed_errors() {
    // `anyhow` is for the command line (src/cli/); the library returns `crate::error::Error`, whose
    // `ErrorKind` a caller can match.
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    sources(&src, &mut files);
    let offenders: Vec<String> = files
        .iter()
        .filter(|f| !f.starts_with(src.join("cli")) && f.as_path() != src.join("main.rs"))
        .filter(|f| code_of(&std::fs::read_to_string(f).unwrap()).contains("anyhow"))
        .map(|f| f.strip_prefix(&src).unwrap().display().to_string())
        .collect();
    assert!(
        offenders.is_empty(),
        "library files use anyhow (use crate::error::{{Error, Result}} instead): {offenders:?}"
    );
}
