//! The dope sheet and graph view layout figures without the rest of `inbetween
//! bench`: `cargo run -p inbetween-editor --example sheet_bench -- [CLIP.bvh] [REPEATS]`
//! (default `$INBETWEEN_DATA/cmu_daz/07_05.bvh`, 43 joints). Medians; compare runs made on the
//! same machine state only.

use std::path::PathBuf;

use inbetween_io::{LoadOptions, load_motion};

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let clip = args.next().map_or_else(
        || {
            let data = std::env::var_os("INBETWEEN_DATA")
                .map_or_else(|| PathBuf::from("../shared/data"), PathBuf::from);
            data.join("cmu_daz/07_05.bvh")
        },
        PathBuf::from,
    );
    let repeats: usize = args.next().map_or(Ok(20), |r| r.parse())?;
    let motion = load_motion(&clip, &LoadOptions::default())?;
    let work = inbetween_editor::bench::sheet_work(&motion, 500, repeats)?;
    println!(
        "dope sheet layout: {:.3} ms median ({} joints, {} keys, every group open; target < 2 ms)",
        work.dope_sheet_secs * 1e3,
        work.joints,
        work.keys
    );
    println!(
        "dope sheet layout after an edit: {:.3} ms median (the key marks made again)",
        work.dope_sheet_edit_secs * 1e3
    );
    println!(
        "graph view layout: {:.3} ms median (one joint, {} frames; target < 2 ms)",
        work.graph_secs * 1e3,
        work.graph_frames
    );
    Ok(())
}
