//! The root library's modules import one way: no circle between its
//! top-level modules (`resources` <- `io` <- `learning` <- `engine` <-
//! `experiments`, with `backends` beside them), and none between the
//! experiments (each imports only experiments before it, as the study
//! reads the mood experiment's networks and the pre-training's policy).
//!
//! An import is any `crate::` path in the code (not in comments), `use`
//! groups included. A module and the modules inside it count as one:
//! `experiments/mod.rs` lists its experiments and they name its interface.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The modules of the library under `src`, each with its source: module
/// path (`engine::scenario`) from file path (`src/engine/scenario.rs`,
/// `src/engine/mod.rs` for `engine`). The binary's files (`main.rs`,
/// `cli/`) are another crate and are left out.
fn modules(src: &Path) -> BTreeMap<String, String> {
    let mut out = BTreeMap::new();
    let mut stack: Vec<PathBuf> = vec![src.to_owned()];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).expect("a source folder") {
            let path = entry.expect("an entry").path();
            if path.is_dir() {
                if path != src.join("cli") {
                    stack.push(path);
                }
                continue;
            }
            if path.extension().is_none_or(|e| e != "rs") || path == src.join("main.rs") {
                continue;
            }
            let relative = path
                .strip_prefix(src)
                .expect("inside src")
                .with_extension("");
            let mut parts: Vec<String> = relative
                .components()
                .map(|c| c.as_os_str().to_string_lossy().into_owned())
                .collect();
            if matches!(parts.last().map(String::as_str), Some("mod" | "lib")) {
                parts.pop();
            }
            let text = std::fs::read_to_string(&path).expect("a source file");
            out.insert(parts.join("::"), text);
        }
    }
    out
}

/// The `crate::` paths a source names outside comments, `use crate::{a,
/// b::{c, d}}` groups expanded to `a`, `b::c` and `b::d`.
fn crate_paths(text: &str) -> Vec<String> {
    let code: String = text
        .lines()
        .map(|l| match l.find("//") {
            Some(i) => &l[..i],
            None => l,
        })
        .collect::<Vec<_>>()
        .join("\n");
    let mut out = Vec::new();
    let bytes = code.as_bytes();
    let mut at = 0;
    while let Some(found) = code[at..].find("crate::") {
        let start = at + found + "crate::".len();
        // Not part of a longer name (`affcore_crate::`).
        let before = code[..at + found].chars().next_back();
        at = start;
        if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
            continue;
        }
        if bytes.get(start) == Some(&b'{') {
            let Some(end) = matching_brace(&code[start..]) else {
                continue;
            };
            expand_group("", &code[start + 1..start + end], &mut out);
            at = start + end;
        } else {
            out.push(path_at(&code[start..]));
        }
    }
    out
}

/// The `a::b::c` path at the start of `text`.
fn path_at(text: &str) -> String {
    let end = text
        .find(|c: char| !(c.is_alphanumeric() || c == '_' || c == ':'))
        .unwrap_or(text.len());
    text[..end].trim_end_matches(':').to_owned()
}

/// Where the brace opening `text` closes.
fn matching_brace(text: &str) -> Option<usize> {
    let mut depth = 0usize;
    for (i, c) in text.char_indices() {
        match c {
            '{' => depth += 1,
            '}' => {
                depth -= 1;
                if depth == 0 {
                    return Some(i);
                }
            }
            _ => {}
        }
    }
    None
}

/// Expands the items of a `use` group below `prefix`.
fn expand_group(prefix: &str, group: &str, out: &mut Vec<String>) {
    let mut depth = 0usize;
    let mut item_start = 0;
    let mut items = Vec::new();
    for (i, c) in group.char_indices() {
        match c {
            '{' => depth += 1,
            '}' => depth -= 1,
            ',' if depth == 0 => {
                items.push(&group[item_start..i]);
                item_start = i + 1;
            }
            _ => {}
        }
    }
    items.push(&group[item_start..]);
    for item in items {
        let item = item.trim();
        if item.is_empty() {
            continue;
        }
        match item.find('{') {
            Some(open) => {
                let head = item[..open].trim().trim_end_matches("::");
                let inner = &item[open + 1..item.rfind('}').unwrap_or(item.len())];
                expand_group(&join(prefix, head), inner, out);
            }
            None => out.push(join(prefix, &path_at(item))),
        }
    }
}

fn join(prefix: &str, path: &str) -> String {
    match (prefix.is_empty(), path.is_empty()) {
        (true, _) => path.to_owned(),
        (_, true) => prefix.to_owned(),
        _ => format!("{prefix}::{path}"),
    }
}

/// The module a path names: its longest prefix that is a module.
fn module_of<'m>(path: &str, modules: &'m BTreeMap<String, String>) -> Option<&'m str> {
    let segments: Vec<&str> = path.split("::").collect();
    (1..=segments.len()).rev().find_map(|n| {
        modules
            .get_key_value(&segments[..n].join("::"))
            .map(|(k, _)| k.as_str())
    })
}

/// The imports between the groups `group` puts modules in (a module not
/// in a group is left out); a module inside another counts as the same.
fn graph(
    modules: &BTreeMap<String, String>,
    group: impl Fn(&str) -> Option<String>,
) -> BTreeMap<String, BTreeSet<String>> {
    let mut edges: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for (name, text) in modules {
        let Some(from) = group(name) else { continue };
        for path in crate_paths(text) {
            let Some(to) = module_of(&path, modules).and_then(&group) else {
                continue;
            };
            let nested =
                from.starts_with(&format!("{to}::")) || to.starts_with(&format!("{from}::"));
            if to != from && !nested {
                edges.entry(from.clone()).or_default().insert(to);
            }
        }
    }
    edges
}

/// A circle of imports in `edges`, if there is one, as the modules in turn.
fn circle(edges: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    #[derive(Clone, Copy, PartialEq)]
    enum Mark {
        Open,
        Done,
    }
    fn visit(
        node: &str,
        edges: &BTreeMap<String, BTreeSet<String>>,
        marks: &mut BTreeMap<String, Mark>,
        path: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        marks.insert(node.to_owned(), Mark::Open);
        path.push(node.to_owned());
        for next in edges.get(node).into_iter().flatten() {
            match marks.get(next.as_str()) {
                Some(Mark::Open) => {
                    let from = path.iter().position(|p| p == next).unwrap_or(0);
                    let mut found = path[from..].to_vec();
                    found.push(next.clone());
                    return Some(found);
                }
                Some(Mark::Done) => {}
                None => {
                    if let Some(found) = visit(next, edges, marks, path) {
                        return Some(found);
                    }
                }
            }
        }
        path.pop();
        marks.insert(node.to_owned(), Mark::Done);
        None
    }
    let mut marks = BTreeMap::new();
    for node in edges.keys() {
        if !marks.contains_key(node.as_str())
            && let Some(found) = visit(node, edges, &mut marks, &mut Vec::new())
        {
            return Some(found);
        }
    }
    None
}

fn top_level(module: &str) -> Option<String> {
    module.split("::").next().map(str::to_owned)
}

fn experiment(module: &str) -> Option<String> {
    let mut parts = module.split("::");
    match (parts.next(), parts.next()) {
        (Some("experiments"), Some(name)) => Some(format!("experiments::{name}")),
        _ => None,
    }
}

#[test]
fn the_root_library_s_modules_import_one_way() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let modules = modules(&src);
    assert!(modules.contains_key("engine::scenario") && modules.contains_key("experiments::study"));
    let layers = graph(&modules, top_level);
    assert!(
        layers
            .get("experiments")
            .is_some_and(|to| to.contains("engine")),
        "the check reads the imports: {layers:?}"
    );
    if let Some(found) = circle(&layers) {
        panic!(
            "an import circle between top-level modules: {}",
            found.join(" -> ")
        );
    }
    let experiments = graph(&modules, experiment);
    assert!(
        experiments
            .get("experiments::study")
            .is_some_and(|to| to.contains("experiments::mood")),
        "the check reads the experiments' imports: {experiments:?}"
    );
    if let Some(found) = circle(&experiments) {
        panic!(
            "an import circle between experiments: {}",
            found.join(" -> ")
        );
    }
}

#[test]
fn the_import_check_finds_a_planted_circle() {
    let modules: BTreeMap<String, String> = [
        ("a", "use crate::b::{Thing, inner::{One, Two}};"),
        (
            "b",
            "// crate::a is only named in a comment\nfn f() { crate::c::go(); }",
        ),
        ("b::inner", ""),
        ("c", "use crate::{x, a::Item};"),
        ("x", "pub fn x() {}"),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_owned(), v.to_owned()))
    .collect();
    assert_eq!(
        crate_paths("use crate::{x, a::{B, c::D}}; let _ = crate::y::z(); affcore_crate::q"),
        ["x", "a::B", "a::c::D", "y::z"]
    );
    let edges = graph(&modules, top_level);
    assert_eq!(
        circle(&edges),
        Some(vec![
            "a".to_owned(),
            "b".to_owned(),
            "c".to_owned(),
            "a".to_owned()
        ])
    );
    let mut cut = modules.clone();
    cut.insert("c".to_owned(), "use crate::x;".to_owned());
    assert_eq!(circle(&graph(&cut, top_level)), None);
}
