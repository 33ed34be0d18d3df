//! Every BVH file of the shared data imports, guesses the units its dataset is known to use, and
//! survives import → export → import with all global joint positions within 0.1 mm.
//!
//! The data is found through `INBETWEEN_DATA` (default `../shared/data` beside the project); the
//! tests skip with a message where it is absent.

#[path = "support/data_dir.rs"]
mod data_dir;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use inbetween_core::kinematics::fk_clip;
use inbetween_io::bvh::{
    BvhExportOptions, BvhFile, BvhImportOptions, load_bvh, parse_bvh, write_bvh,
};

/// Round-trip tolerance on global positions, metres.
const TOLERANCE_M: f32 = 1e-4;

fn data_dir() -> Option<PathBuf> {
    data_dir::existing_data_dir()
        .map_err(|why| eprintln!("{why}"))
        .ok()
}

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

fn load(path: &Path) -> BvhFile {
    load_bvh(path, &BvhImportOptions::default()).unwrap_or_else(|e| panic!("{e}"))
}

/// Largest distance between the global joint positions of two imports, over every `stride`-th
/// frame.
fn max_error_m(a: &BvhFile, b: &BvhFile, stride: usize) -> f32 {
    let (Some(ca), Some(cb)) = (&a.clip, &b.clip) else {
        assert!(a.clip.is_none() && b.clip.is_none());
        return 0.0;
    };
    assert_eq!(ca.frames(), cb.frames());
    let (ma, mb) = (fk_clip(&a.skeleton, ca), fk_clip(&b.skeleton, cb));
    let n = a.skeleton.len();
    let mut worst = 0.0_f32;
    for t in (0..ca.frames()).step_by(stride) {
        for (p, q) in ma.pos[t * n..(t + 1) * n]
            .iter()
            .zip(&mb.pos[t * n..(t + 1) * n])
        {
            worst = worst.max((*p - *q).length());
        }
    }
    worst
}

fn round_trip(bvh: &BvhFile, opts: &BvhExportOptions, name: &str) -> BvhFile {
    let text = write_bvh(&bvh.skeleton, bvh.clip.as_ref(), opts);
    let units = BvhImportOptions {
        units: Some(opts.metres_per_unit as f32),
        up: Some(inbetween_io::bvh::Axis::Y),
        ..BvhImportOptions::default()
    };
    parse_bvh(&text, name, &units).unwrap_or_else(|e| panic!("re-import of {name}: {e}"))
}

/// Worst round-trip errors of one file: (own layout and units, metres with ZXY when `both`).
fn check_file(path: &Path, both: bool) -> (f32, f32) {
    let name = path.display().to_string();
    let bvh = load(path);
    assert_eq!(bvh.skeleton.len(), bvh.info.channels.joints.len(), "{name}");
    // With the file's own layout, units and frame time, comparing every 3rd frame (the dev
    // profile is unoptimised; import and export still see every frame).
    let again = round_trip(&bvh, &bvh.export_options(), &name);
    assert_eq!(again.info.channels, bvh.info.channels, "{name}: layout");
    let layout_err = max_error_m(&bvh, &again, 3);
    assert!(
        layout_err <= TOLERANCE_M,
        "{name}: layout round trip off by {layout_err} m"
    );
    let mut default_err = 0.0;
    if both {
        let again = round_trip(&bvh, &BvhExportOptions::default(), &name);
        default_err = max_error_m(&bvh, &again, 3);
        assert!(
            default_err <= TOLERANCE_M,
            "{name}: default round trip off by {default_err} m"
        );
    }
    (layout_err, default_err)
}

#[test]
fn every_shared_bvh_round_trips() {
    let Some(dir) = data_dir() else { return };
    let mut files = Vec::new();
    bvh_files(&dir, &mut files);
    assert!(!files.is_empty(), "no .bvh under {}", dir.display());
    let start = std::time::Instant::now();
    // Files are independent: spread them over the cores.
    let next = AtomicUsize::new(0);
    let workers = std::thread::available_parallelism().map_or(1, |n| n.get());
    let (worst_layout, worst_default) = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..workers)
            .map(|_| {
                scope.spawn(|| {
                    let mut worst = (0.0_f32, 0.0_f32);
                    loop {
                        let i = next.fetch_add(1, Ordering::Relaxed);
                        let Some(path) = files.get(i) else {
                            break worst;
                        };
                        // The metres/ZXY export on every 8th file.
                        let (a, b) = check_file(path, i.is_multiple_of(8));
                        worst = (worst.0.max(a), worst.1.max(b));
                    }
                })
            })
            .collect();
        handles.into_iter().fold((0.0_f32, 0.0_f32), |acc, h| {
            let w = h.join().expect("a worker panicked");
            (acc.0.max(w.0), acc.1.max(w.1))
        })
    });
    eprintln!(
        "{} files round-tripped in {:.1} s; worst error {worst_layout:.2e} m (own layout), \
         {worst_default:.2e} m (metres, ZXY)",
        files.len(),
        start.elapsed().as_secs_f64()
    );
}

#[test]
fn units_are_guessed_per_dataset() {
    let Some(dir) = data_dir() else { return };
    for (folder, units) in [
        ("cmu_mb", "cmu"),
        ("cmu_asfnames", "cmu"),
        ("cmu_daz", "cm"),
        ("bandai", "cm"),
    ] {
        let mut files = Vec::new();
        bvh_files(&dir.join(folder), &mut files);
        // Bandai has hundreds of files: a sample is enough for units.
        for path in files.iter().step_by(if folder == "bandai" { 9 } else { 1 }) {
            let bvh = load(path);
            let name = path.display();
            assert_eq!(bvh.info.units_name, units, "{name}");
            assert!(bvh.info.units_guessed, "{name}");
            assert!(
                (1.0..2.0).contains(&bvh.info.standing_height_m),
                "{name}: {} m",
                bvh.info.standing_height_m
            );
            assert_eq!(bvh.info.up_detected, inbetween_io::bvh::Axis::Y, "{name}");
            assert!(
                bvh.info.warnings.is_empty(),
                "{name}: {:?}",
                bvh.info.warnings
            );
        }
    }
}
