//! The property that the fuzzers check on every input the importer accepts: it exports to text
//! that imports again with the same joints, frames and global joint positions. Shared by
//! `tests/bvh_fuzz.rs` and the cargo-fuzz target (`fuzz/fuzz_targets/bvh_import.rs`).

use inbetween_core::kinematics::fk_clip;
use inbetween_io::bvh::{
    Axis, BvhExportOptions, BvhFile, BvhImportOptions, parse_bvh, parse_bvh_bytes, write_bvh,
};

/// Exports `bvh` with `opts`, imports the text again and compares.
pub fn assert_reimports(bvh: &BvhFile, opts: &BvhExportOptions) {
    let text = write_bvh(&bvh.skeleton, bvh.clip.as_ref(), opts);
    let units = BvhImportOptions {
        units: Some(opts.metres_per_unit as f32),
        up: Some(Axis::Y),
        ..BvhImportOptions::default()
    };
    let again = parse_bvh(&text, "exported.bvh", &units)
        .unwrap_or_else(|e| panic!("exported text does not import: {e}\n{text}"));
    assert_eq!(again.skeleton.len(), bvh.skeleton.len());
    assert_eq!(
        again.clip.as_ref().map(inbetween_core::Clip::frames),
        bvh.clip.as_ref().map(inbetween_core::Clip::frames)
    );
    if let (Some(a), Some(b)) = (&bvh.clip, &again.clip) {
        let (ma, mb) = (fk_clip(&bvh.skeleton, a), fk_clip(&again.skeleton, b));
        for (p, q) in ma.pos.iter().zip(&mb.pos) {
            // Relative: fuzzed files hold any magnitude, and f32 keeps about 7 digits. Per
            // component, as a squared length overflows f32 beyond 1e19.
            let scale = 1.0 + p.abs().max_element().max(q.abs().max_element());
            let diff = (*p - *q).abs().max_element();
            assert!(diff <= 1e-4 * scale, "{p:?} vs {q:?}\n{text}");
        }
    }
}

/// Whatever the importer accepts is within [`inbetween_core::limits`], and resampling it to the
/// models' 30 fps either stays within them or is refused: never a silently empty clip.
pub fn assert_within_limits(bvh: &BvhFile) {
    use inbetween_core::limits;
    let s = &bvh.skeleton;
    assert!(s.len() <= limits::MAX_JOINTS, "{} joints", s.len());
    let depth = s.depths().into_iter().max().unwrap_or(0);
    assert!(depth <= limits::MAX_DEPTH, "depth {depth}");
    if let Some(clip) = &bvh.clip {
        assert!(limits::check_frames(clip.frames(), clip.num_joints()).is_ok());
        assert!(limits::check_fps(clip.fps()).is_ok(), "{} fps", clip.fps());
        if let Ok(at_30) = clip.resampled(30.0) {
            assert!(at_30.frames() > 0 || clip.frames() == 0);
            assert!(limits::check_frames(at_30.frames(), at_30.num_joints()).is_ok());
        }
    }
}

/// Imports arbitrary bytes (as bytes and as lossy text, with default and with forced options);
/// whatever is accepted is within the limits and must round-trip through export.
pub fn check_input(data: &[u8]) {
    let _ = parse_bvh_bytes(data, "fuzz.bvh", &BvhImportOptions::default());
    let text = String::from_utf8_lossy(data);
    let forced = BvhImportOptions {
        units: Some(0.01),
        up: Some(Axis::Z),
        facing_fix: true,
        fps: None,
    };
    for opts in [BvhImportOptions::default(), forced] {
        if let Ok(bvh) = parse_bvh(&text, "fuzz.bvh", &opts) {
            assert_within_limits(&bvh);
            assert_reimports(&bvh, &bvh.export_options());
            assert_reimports(&bvh, &BvhExportOptions::default());
        }
    }
}
