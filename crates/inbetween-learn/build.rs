//! Embeds the bundled models (`assets/models` at the workspace root) into the library, so that an
//! installed or copied binary carries them: writes `bundled_models.rs` into `OUT_DIR`, a list of
//! (path inside the store, file contents) pairs, sorted by path.

use std::path::{Path, PathBuf};

fn files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        if path.is_dir() {
            files(&path, out);
        } else {
            out.push(path);
        }
    }
}

fn main() {
    let manifest = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets it"));
    let store = manifest.join("../../assets/models");
    println!("cargo:rerun-if-changed={}", store.display());
    let mut found = Vec::new();
    files(&store, &mut found);
    found.sort();
    let mut code = String::from("&[\n");
    for path in &found {
        println!("cargo:rerun-if-changed={}", path.display());
        let relative = path.strip_prefix(&store).expect("under the store");
        let parts: Vec<String> = relative
            .components()
            .map(|c| c.as_os_str().to_string_lossy().into_owned())
            .collect();
        code.push_str(&format!(
            "    ({:?}, include_bytes!({:?}) as &[u8]),\n",
            parts.join("/"),
            path.canonicalize().expect("a file of the store")
        ));
    }
    code.push(']');
    let out =
        PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets it")).join("bundled_models.rs");
    std::fs::write(out, code).expect("OUT_DIR is writable");
}
