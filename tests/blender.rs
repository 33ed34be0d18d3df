//! The Blender add-on (`blender/inbetween`) end to end: Blender, headless, runs
//! `tests/blender/test_fill.py`, which imports a BVH clip, keeps every 10th frame as keys, fills
//! through the add-on with this build's `inbetween` and compares the filled frames with
//! `inbetween interpolate` on the same keys. Skips, saying why, where `blender` is not on PATH.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

/// `name` on PATH, as a shell would find it.
fn on_path(name: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .map(|dir| dir.join(name))
        .find(|p| p.is_file())
}

#[test]
fn the_blender_addon_fills_like_the_cli() {
    let Some(blender) = on_path("blender") else {
        eprintln!(
            "skipped: `blender` is not on PATH (Debian: apt-get install blender), so the add-on's test did not run"
        );
        return;
    };
    // A `blender` that cannot start here (no libraries, no display stubs) is no test failure of ours.
    match Command::new(&blender).args(["-b", "--version"]).output() {
        Ok(out) if out.status.success() => {}
        Ok(out) => {
            eprintln!(
                "skipped: `{} -b --version` failed: {}",
                blender.display(),
                String::from_utf8_lossy(&out.stderr)
            );
            return;
        }
        Err(e) => {
            eprintln!("skipped: `{}` does not start: {e}", blender.display());
            return;
        }
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let work = std::env::temp_dir().join(format!("inbetween-blender-test-{}", std::process::id()));
    std::fs::create_dir_all(&work).expect("a scratch folder");
    // An empty user store: the models found are the bundled ones, whatever this machine holds.
    let models = work.join("models");
    let started = Instant::now();
    let out = Command::new(&blender)
        .args([
            "-b",
            "--factory-startup",
            "--python-exit-code",
            "1",
            "--python",
        ])
        .arg(root.join("tests/blender/test_fill.py"))
        .env("INBETWEEN_BIN", env!("CARGO_BIN_EXE_inbetween"))
        .env("INBETWEEN_ADDON_DIR", root.join("blender"))
        .env("INBETWEEN_TEST_DIR", &work)
        .env("INBETWEEN_MODELS", &models)
        // The add-on's folder stays as committed: no `__pycache__`.
        .env("PYTHONDONTWRITEBYTECODE", "1")
        .output()
        .expect("blender runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    println!("{stdout}");
    eprintln!("{stderr}");
    assert!(
        out.status.success(),
        "the Blender test failed ({}); its output is above",
        out.status
    );
    assert!(
        stdout.contains("ALL BLENDER CHECKS PASSED"),
        "the Blender test did not reach its end; its output is above"
    );
    println!("Blender test took {:.1} s", started.elapsed().as_secs_f64());
    let _ = std::fs::remove_dir_all(&work);
}
