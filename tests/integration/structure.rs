//! The code's shape: no module of a crate imports one that imports it back (directly or round
//! a longer loop), in every crate of the workspace. A module is a file (`a/b.rs` is `a::b`,
//! `a/mod.rs` is `a`); an import is a `crate::a::b` or `super::…` path anywhere in it (its
//! tests too; `{…}` groups expanded). A module and the modules inside it are one room: a child
//! naming its parent is not a loop.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

const CRATES: [&str; 7] =
    ["wasm-core/model", "wasm-core/analysis", "wasm-core/browser", "wasm-core/tune", "server", "python", "xtask"];

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

fn module_name(src: &Path, file: &Path) -> String {
    let rel = file.strip_prefix(src).unwrap().with_extension("");
    let mut parts: Vec<String> = rel.iter().map(|s| s.to_string_lossy().into_owned()).collect();
    if matches!(parts.last().map(String::as_str), Some("mod" | "lib" | "main")) {
        parts.pop();
    }
    parts.join("::")
}

/// The module paths a file names, from the crate's root: `crate::a::b`, and `super::…` from
/// module `module` (`a::b`'s `super` is `a`), with `{…}` groups expanded at any depth.
fn crate_paths(text: &str, module: &str) -> Vec<Vec<String>> {
    fn ident(s: &str) -> String {
        s.chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect()
    }
    /// The paths of a use tree (`a::b`, `a::{b, c::d}`) under `prefix`.
    fn tree(s: &str, prefix: &[String], out: &mut Vec<Vec<String>>) {
        let mut segs = prefix.to_vec();
        let mut r = s.trim_start();
        loop {
            if let Some(group) = r.strip_prefix('{') {
                let (mut depth, mut start) = (0, 0);
                for (i, c) in group.char_indices() {
                    match c {
                        '{' => depth += 1,
                        '}' if depth == 0 => {
                            tree(&group[start..i], &segs, out);
                            return;
                        }
                        '}' => depth -= 1,
                        ',' if depth == 0 => {
                            tree(&group[start..i], &segs, out);
                            start = i + 1;
                        }
                        _ => {}
                    }
                }
                return;
            }
            let s = ident(r);
            if s.is_empty() {
                break;
            }
            r = &r[s.len()..];
            segs.push(s);
            match r.strip_prefix("::") {
                Some(next) => r = next,
                None => break,
            }
        }
        out.push(segs);
    }
    let code: String = text.lines().filter(|l| !l.trim_start().starts_with("//")).collect::<Vec<_>>().join("\n");
    let parent: Vec<String> = {
        let mut p: Vec<String> = module.split("::").filter(|s| !s.is_empty()).map(String::from).collect();
        p.pop();
        p
    };
    let mut out = Vec::new();
    for (i, _) in code.match_indices("crate::") {
        if !code[..i].ends_with(|c: char| c.is_alphanumeric() || c == '_') {
            tree(&code[i + "crate::".len()..], &[], &mut out);
        }
    }
    for (i, _) in code.match_indices("super::") {
        if code[..i].ends_with(|c: char| c.is_alphanumeric() || c == '_' || c == ':') {
            continue; // `super::super::` is read from its first `super`
        }
        let (mut base, mut rest) = (parent.clone(), &code[i + "super::".len()..]);
        while let Some(r) = rest.strip_prefix("super::") {
            base.pop();
            rest = r;
        }
        tree(rest, &base, &mut out);
    }
    out
}

/// Each module's imports of other modules (not its own parents or children).
fn graph(src: &Path) -> BTreeMap<String, BTreeSet<String>> {
    let mut files = Vec::new();
    rust_files(src, &mut files);
    let texts: BTreeMap<String, String> =
        files.iter().map(|f| (module_name(src, f), std::fs::read_to_string(f).unwrap())).collect();
    let within = |a: &str, b: &str| b.is_empty() || a == b || a.starts_with(&format!("{b}::"));
    let mut g = BTreeMap::new();
    for (m, text) in &texts {
        let mut to = BTreeSet::new();
        for path in crate_paths(text, m) {
            // The longest prefix that is a module.
            let target = (1..=path.len()).rev().map(|n| path[..n].join("::")).find(|p| texts.contains_key(p));
            if let Some(t) = target {
                if !within(m, &t) && !within(&t, m) {
                    to.insert(t);
                }
            }
        }
        g.insert(m.clone(), to);
    }
    g
}

/// A loop through `start`, if any: the modules along it.
fn loop_through(g: &BTreeMap<String, BTreeSet<String>>, start: &str) -> Option<Vec<String>> {
    let mut stack = vec![(start.to_string(), vec![start.to_string()])];
    let mut seen = BTreeSet::new();
    while let Some((m, path)) = stack.pop() {
        for next in g.get(&m).into_iter().flatten() {
            if next == start {
                return Some([path.clone(), vec![start.to_string()]].concat());
            }
            if seen.insert(next.clone()) {
                stack.push((next.clone(), [path.clone(), vec![next.clone()]].concat()));
            }
        }
    }
    None
}

#[test]
fn no_module_imports_one_that_imports_it_back() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut loops = Vec::new();
    let mut modules = 0;
    for krate in CRATES {
        let g = graph(&root.join(krate).join("src"));
        modules += g.len();
        for m in g.keys() {
            if let Some(l) = loop_through(&g, m) {
                loops.push(format!("{krate}: {}", l.join(" -> ")));
                break;
            }
        }
    }
    assert!(modules > 60, "read {modules} modules");
    assert!(loops.is_empty(), "import loops:\n{}", loops.join("\n"));
}

#[test]
fn the_loop_finder_finds_a_loop() {
    // Two files naming each other, and a child naming its parent (no loop).
    let dir = std::env::temp_dir().join(format!("ridelab-structure-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("b")).unwrap();
    std::fs::write(dir.join("a.rs"), "use crate::b::Z;").unwrap();
    std::fs::write(dir.join("b/mod.rs"), "pub mod c; fn f() { crate::d::g() }").unwrap();
    std::fs::write(dir.join("b/c.rs"), "use crate::b::Y; pub fn f() { crate::e::h() }").unwrap();
    std::fs::write(dir.join("d.rs"), "use crate::{a, e};").unwrap();
    std::fs::write(dir.join("e.rs"), "// crate::a in a comment is no import").unwrap();
    // Nested groups: f names a and x (not y and z as modules of the root).
    std::fs::write(dir.join("f.rs"), "use crate::{x::{y, z}, a::{self}};").unwrap();
    std::fs::write(dir.join("x.rs"), "pub mod y; pub mod z;").unwrap();
    let g = graph(&dir);
    assert!(loop_through(&g, "e").is_none());
    assert!(loop_through(&g, "b::c").is_none(), "{g:?}");
    assert_eq!(loop_through(&g, "d").unwrap(), ["d", "a", "b", "d"].map(String::from).to_vec());
    assert!(g["f"].contains("a") && g["f"].contains("x"), "{:?}", g["f"]);
    // `super::` from a child file names its parent's siblings.
    std::fs::write(dir.join("b/c.rs"), "use super::super::d::g;").unwrap();
    assert!(graph(&dir)["b::c"].contains("d"));
    std::fs::remove_dir_all(&dir).unwrap();
}
