//! ASF/AMC import against BVH import of the same captures, per frame: CMU's `02_01.amc` and
//! `05_06.amc` (with their `.asf`) and the BVH release of each (`cmu_mb/`), timed in one run so
//! that the figures compare on the same machine state. Medians over repeats.
//!
//! `cargo run -p inbetween-io --example asf_bench [DATA_DIR] [REPEATS]`

use std::path::{Path, PathBuf};
use std::time::Instant;

use inbetween_io::{LoadOptions, load_motion};

/// Median seconds of `repeats` runs of `f`, which returns the frames it read.
fn median_secs(repeats: usize, mut f: impl FnMut() -> usize) -> (f64, usize) {
    let mut times = Vec::with_capacity(repeats);
    let mut frames = 0;
    for _ in 0..repeats.max(1) {
        let start = Instant::now();
        frames = f();
        times.push(start.elapsed().as_secs_f64());
    }
    times.sort_by(f64::total_cmp);
    (times[times.len() / 2], frames)
}

fn frames_of(path: &Path) -> usize {
    let motion = load_motion(path, &LoadOptions::default())
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    motion.clips.iter().map(|c| c.clip.frames()).sum()
}

fn main() {
    let mut args = std::env::args().skip(1);
    let data = args.next().map_or_else(
        || {
            std::env::var_os("INBETWEEN_DATA")
                .map_or_else(|| PathBuf::from("../shared/data"), PathBuf::from)
        },
        PathBuf::from,
    );
    let repeats: usize = args.next().and_then(|r| r.parse().ok()).unwrap_or(9);
    if !data.is_dir() {
        eprintln!(
            "no data folder at {} (pass it, or set INBETWEEN_DATA)",
            data.display()
        );
        std::process::exit(2);
    }
    let build = if cfg!(debug_assertions) {
        "debug"
    } else {
        "release"
    };
    println!("ASF/AMC vs BVH import, {build} build, medians of {repeats} runs");
    let trials = ["02_01", "05_06"];
    let amc: Vec<PathBuf> = trials
        .iter()
        .map(|t| data.join(format!("cmu_asfamc/{t}.amc")))
        .collect();
    let bvh: Vec<PathBuf> = trials
        .iter()
        .map(|t| data.join(format!("cmu_mb/{t}.bvh")))
        .collect();
    let size = |files: &[PathBuf]| -> u64 {
        files
            .iter()
            .filter_map(|p| std::fs::metadata(p).ok())
            .map(|m| m.len())
            .sum()
    };
    // Interleaved, so that a change in machine load hits both.
    let mut amc_runs = Vec::new();
    let mut bvh_runs = Vec::new();
    let mut frames = (0, 0);
    for _ in 0..repeats.max(1) {
        let (a, fa) = median_secs(1, || amc.iter().map(|p| frames_of(p)).sum());
        let (b, fb) = median_secs(1, || bvh.iter().map(|p| frames_of(p)).sum());
        amc_runs.push(a);
        bvh_runs.push(b);
        frames = (fa, fb);
    }
    amc_runs.sort_by(f64::total_cmp);
    bvh_runs.sort_by(f64::total_cmp);
    let (a, b) = (amc_runs[amc_runs.len() / 2], bvh_runs[bvh_runs.len() / 2]);
    let per = |secs: f64, n: usize| secs * 1e6 / n.max(1) as f64;
    println!(
        "AMC + ASF: {:>8.2} µs/frame  ({} frames, {:.1} MB, {:.1} ms)",
        per(a, frames.0),
        frames.0,
        size(&amc) as f64 / 1e6,
        a * 1e3
    );
    println!(
        "BVH:       {:>8.2} µs/frame  ({} frames, {:.1} MB, {:.1} ms)",
        per(b, frames.1),
        frames.1,
        size(&bvh) as f64 / 1e6,
        b * 1e3
    );
    println!(
        "AMC/BVH per frame: {:.2} (target ≤ 1)",
        per(a, frames.0) / per(b, frames.1)
    );
}
