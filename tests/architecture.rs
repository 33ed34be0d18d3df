//! The workspace's layering, read from `cargo metadata`: arrows only point down
//! (binary → editor → learn → io → core), and the core and `io` never reach burn or the UI
//! stack, not even through another crate. Inside the editor no module but the crate root imports
//! the app: the panels and the app meet in the commands, the document and the view.

use std::collections::{BTreeMap, BTreeSet};
use std::process::Command;

use serde_json::Value;

/// The workspace's crates, bottom first.
const LAYERS: [&str; 5] = [
    "inbetween-core",
    "inbetween-io",
    "inbetween-learn",
    "inbetween-editor",
    "inbetween",
];

/// What the core and `io` must not depend on, directly or not (a name or a name's prefix + `-`).
const HEAVY: [&str; 4] = ["burn", "egui", "eframe", "wgpu"];

fn metadata() -> Value {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = Command::new(cargo)
        .args(["metadata", "--format-version", "1", "--manifest-path"])
        .arg(concat!(env!("CARGO_MANIFEST_DIR"), "/Cargo.toml"))
        .output()
        .expect("cargo metadata runs");
    assert!(
        out.status.success(),
        "cargo metadata failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("cargo metadata prints JSON")
}

fn layer(name: &str) -> Option<usize> {
    LAYERS.iter().position(|l| *l == name)
}

#[test]
fn every_crate_depends_only_on_crates_below_it() {
    let meta = metadata();
    let packages = meta["packages"].as_array().expect("packages");
    let members: BTreeSet<&str> = meta["workspace_members"]
        .as_array()
        .expect("members")
        .iter()
        .filter_map(Value::as_str)
        .collect();
    let mut seen = BTreeSet::new();
    for package in packages {
        if !members.contains(package["id"].as_str().unwrap_or_default()) {
            continue;
        }
        let name = package["name"].as_str().expect("name");
        let own = layer(name).unwrap_or_else(|| panic!("{name} is not in LAYERS: place it"));
        seen.insert(name.to_string());
        for dep in package["dependencies"].as_array().expect("dependencies") {
            let dep_name = dep["name"].as_str().expect("dependency name");
            if let Some(theirs) = layer(dep_name) {
                assert!(
                    theirs < own,
                    "{name} depends on {dep_name}, which is not below it ({LAYERS:?}, bottom first)"
                );
            }
        }
    }
    assert_eq!(seen.len(), LAYERS.len(), "crates found: {seen:?}");
}

#[test]
fn core_and_io_never_reach_burn_or_the_ui() {
    let meta = metadata();
    let names: BTreeMap<&str, &str> = meta["packages"]
        .as_array()
        .expect("packages")
        .iter()
        .map(|p| {
            (
                p["id"].as_str().unwrap_or_default(),
                p["name"].as_str().unwrap_or_default(),
            )
        })
        .collect();
    let nodes: BTreeMap<&str, &Value> = meta["resolve"]["nodes"]
        .as_array()
        .expect("resolve")
        .iter()
        .map(|n| (n["id"].as_str().unwrap_or_default(), n))
        .collect();
    for krate in ["inbetween-core", "inbetween-io"] {
        let start = names
            .iter()
            .find(|(_, n)| **n == krate)
            .map(|(id, _)| *id)
            .unwrap_or_else(|| panic!("{krate} not found"));
        // Every crate the library itself builds with (normal and build dependencies).
        let mut stack = vec![(start, vec![krate])];
        let mut visited = BTreeSet::new();
        while let Some((id, path)) = stack.pop() {
            if !visited.insert(id) {
                continue;
            }
            for dep in nodes[id]["deps"].as_array().expect("deps") {
                let only_dev = dep["dep_kinds"]
                    .as_array()
                    .is_some_and(|kinds| kinds.iter().all(|k| k["kind"].as_str() == Some("dev")));
                if only_dev {
                    continue;
                }
                let dep_id = dep["pkg"].as_str().expect("pkg");
                let dep_name = names[dep_id];
                let heavy = HEAVY
                    .iter()
                    .any(|h| dep_name == *h || dep_name.starts_with(&format!("{h}-")));
                let mut chain = path.clone();
                chain.push(dep_name);
                assert!(!heavy, "{krate} reaches {dep_name}: {}", chain.join(" → "));
                stack.push((dep_id, chain));
            }
        }
    }
}

/// The editor's modules, each as its path under `src/` and its code without comments.
fn editor_modules() -> Vec<(String, String)> {
    fn walk(dir: &std::path::Path, root: &std::path::Path, out: &mut Vec<(String, String)>) {
        for entry in std::fs::read_dir(dir).expect("the editor's sources") {
            let path = entry.expect("an entry").path();
            if path.is_dir() {
                walk(&path, root, out);
            } else if path.extension().is_some_and(|e| e == "rs") {
                let text = std::fs::read_to_string(&path).expect("a source file");
                let code: String = text
                    .lines()
                    .map(|line| line.split("//").next().unwrap_or_default())
                    .collect::<Vec<_>>()
                    .join("\n");
                let name = path.strip_prefix(root).expect("under src");
                out.push((name.to_string_lossy().replace('\\', "/"), code));
            }
        }
    }
    let root = std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/crates/inbetween-editor/src"
    ));
    let mut out = Vec::new();
    walk(root, root, &mut out);
    assert!(out.len() > 10, "the editor's modules: {out:?}");
    out
}

#[test]
fn no_editor_module_but_the_crate_root_imports_the_app() {
    // The panels push commands (`command.rs`) and read the document and its view; the app
    // carries those out. Were a panel to import the app, the two would import each other.
    // The benchmarks drive the whole app, as the window does, and take it from the crate root.
    let mut offenders = Vec::new();
    for (name, code) in editor_modules() {
        if name == "lib.rs" || name == "app.rs" {
            continue;
        }
        let names_module = ["crate::app", "super::app", "use app"]
            .iter()
            .any(|path| code.contains(path));
        let takes_app = code.contains("EditorApp") && name != "bench.rs";
        if names_module || takes_app {
            offenders.push(name);
        }
    }
    assert!(
        offenders.is_empty(),
        "these editor modules import the app (move what they need into command.rs, the \
         document or the view): {offenders:?}"
    );
}
