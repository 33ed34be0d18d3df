//! Where the tests find real motion capture: `INBETWEEN_DATA`, else `shared/data` beside the
//! workspace's checkout (`../shared/data` from the workspace root, the folder with
//! `Cargo.lock`). Tests skip when it is absent.

use std::path::{Path, PathBuf};

/// `../shared/data` from the workspace root above this test's package.
fn beside_the_checkout() -> PathBuf {
    let package = Path::new(env!("CARGO_MANIFEST_DIR"));
    let root = package
        .ancestors()
        .find(|dir| dir.join("Cargo.lock").is_file())
        .unwrap_or(package);
    root.join("../shared/data")
}

/// The data folder if it exists, else why not (tests print it and skip).
pub fn existing_data_dir() -> Result<PathBuf, String> {
    let dir = std::env::var_os("INBETWEEN_DATA").map_or_else(beside_the_checkout, PathBuf::from);
    if dir.is_dir() {
        Ok(dir)
    } else {
        Err(format!(
            "skipping: no shared data at {} (set INBETWEEN_DATA to the data folder)",
            dir.display()
        ))
    }
}
