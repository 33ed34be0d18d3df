//! The property the ASF/AMC fuzzers check: any pair of texts gives a file or a typed error,
//! never a panic, and whatever is accepted exports to BVH that imports again with the same
//! joints, frames and global joint positions. Shared by `tests/asf_fuzz.rs` and the cargo-fuzz
//! target (`fuzz/fuzz_targets/asf_import.rs`).

use inbetween_core::kinematics::fk_clip;
use inbetween_io::asf::{AmcFile, AmcImportOptions, parse_asf_amc, parse_asf_bytes};
use inbetween_io::bvh::{
    Axis, BvhExportOptions, BvhImportOptions, RotationOrder, parse_bvh, write_bvh,
};

/// Exports an accepted file as BVH, imports it again and compares global positions.
pub fn assert_reimports(file: &AmcFile) {
    let opts = BvhExportOptions {
        metres_per_unit: f64::from(file.info.metres_per_unit),
        rotation_order: RotationOrder::ZYX,
        ..BvhExportOptions::default()
    };
    let text = write_bvh(&file.skeleton, file.clip.as_ref(), &opts);
    let units = BvhImportOptions {
        units: Some(file.info.metres_per_unit),
        up: Some(Axis::Y),
        ..BvhImportOptions::default()
    };
    let again = parse_bvh(&text, "exported.bvh", &units)
        .unwrap_or_else(|e| panic!("exported text does not import: {e}\n{text}"));
    assert_eq!(again.skeleton.len(), file.skeleton.len());
    assert_eq!(
        again.clip.as_ref().map(inbetween_core::Clip::frames),
        file.clip.as_ref().map(inbetween_core::Clip::frames)
    );
    if let (Some(a), Some(b)) = (&file.clip, &again.clip) {
        let (ma, mb) = (fk_clip(&file.skeleton, a), fk_clip(&again.skeleton, b));
        for (p, q) in ma.pos.iter().zip(&mb.pos) {
            let scale = 1.0 + p.abs().max_element().max(q.abs().max_element());
            let diff = (*p - *q).abs().max_element();
            assert!(diff <= 1e-4 * scale, "{p:?} vs {q:?}\n{text}");
        }
    }
}

/// Parses an ASF and an AMC made of arbitrary bytes, with default and with forced options.
pub fn check_pair(asf: &[u8], amc: &[u8]) {
    let _ = parse_asf_bytes(asf, "fuzz.asf");
    let asf = String::from_utf8_lossy(asf);
    let amc = String::from_utf8_lossy(amc);
    let forced = AmcImportOptions {
        asf: None,
        metres_per_unit: Some(0.01),
        fps: Some(30.0),
    };
    for opts in [AmcImportOptions::default(), forced] {
        if let Ok(file) = parse_asf_amc(&asf, "fuzz.asf", &amc, "fuzz.amc", &opts) {
            assert_reimports(&file);
        }
    }
}

/// One input of the cargo-fuzz target: the ASF before the first NUL byte, the AMC after it.
pub fn check_input(data: &[u8]) {
    let split = data.iter().position(|&b| b == 0).unwrap_or(data.len());
    let (asf, amc) = data.split_at(split);
    check_pair(asf, amc.get(1..).unwrap_or(&[]));
}
