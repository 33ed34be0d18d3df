//! Times importing every BVH file under a folder plus FK of every frame (the BVH importer's
//! performance budget: all of `../shared/data` in under 3 s in release mode).
//!
//! `cargo run --release --example bvh_import_bench [folder] [--verbose]` (folder: `$INBETWEEN_DATA`,
//! default `../shared/data`)

use std::path::{Path, PathBuf};
use std::time::Instant;

use inbetween::core::kinematics::fk_clip;
use inbetween::io::bvh::{BvhImportOptions, load_bvh};

fn bvh_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    let mut paths: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
    paths.sort();
    for path in paths {
        if path.is_dir() {
            bvh_files(&path, out);
        } else if path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("bvh"))
        {
            out.push(path);
        }
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let verbose = args.iter().any(|a| a == "--verbose");
    let dir = args
        .iter()
        .find(|a| !a.starts_with("--"))
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            std::env::var_os("INBETWEEN_DATA").map_or_else(
                || PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data"),
                PathBuf::from,
            )
        });
    let mut files = Vec::new();
    bvh_files(&dir, &mut files);
    let bytes: u64 = files
        .iter()
        .filter_map(|f| std::fs::metadata(f).ok())
        .map(|m| m.len())
        .sum();

    let start = Instant::now();
    let (mut frames, mut failures, mut checksum) = (0_usize, 0_usize, 0.0_f64);
    for path in &files {
        match load_bvh(path, &BvhImportOptions::default()) {
            Ok(bvh) => {
                if let Some(clip) = &bvh.clip {
                    let motion = fk_clip(&bvh.skeleton, clip);
                    frames += clip.frames();
                    checksum += f64::from(motion.pos.last().map_or(0.0, |p| p.y));
                }
                if verbose {
                    let i = &bvh.info;
                    println!(
                        "{}: {} joints, {} frames, units {} ({}), height {:.3} m, up {:?}{}",
                        path.display(),
                        bvh.skeleton.len(),
                        i.frames,
                        i.units_name,
                        i.metres_per_unit,
                        i.standing_height_m,
                        i.up_detected,
                        if i.warnings.is_empty() {
                            String::new()
                        } else {
                            format!(", warnings: {:?}", i.warnings)
                        }
                    );
                }
            }
            Err(e) => {
                failures += 1;
                eprintln!("{e}");
            }
        }
    }
    let secs = start.elapsed().as_secs_f64();
    #[allow(clippy::cast_precision_loss)]
    let mb = bytes as f64 / 1e6;
    println!(
        "{} files ({mb:.1} MB, {frames} frames) imported + FK in {secs:.3} s ({:.0} MB/s), {failures} failed (checksum {checksum:.3})",
        files.len(),
        mb / secs
    );
}
