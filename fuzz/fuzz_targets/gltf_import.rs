//! Fuzzes the glTF importer (and the exporter on whatever imports): raw bytes, and structured
//! mutations of a small generated GLB, whose JSON values and BIN bytes the input rewrites.
//!
//! Input layout: byte 0 picks the mode; the rest is either the file itself (mode 0) or a list of
//! 3-byte edits `(where, where, what)` applied to the generated file.

#![no_main]

use std::sync::OnceLock;

use glam::{Quat, Vec3};
use inbetween_core::{Clip, Joint, Skeleton};
use inbetween_io::gltf::{GltfExportOptions, GltfImportOptions, parse_gltf, write_glb};
use libfuzzer_sys::fuzz_target;
use serde_json::{Value, json};

/// The template: a 4-joint rig with rest rotations and an animated offset, as a GLB split into
/// its JSON and BIN chunks.
fn template() -> &'static (Value, Vec<u8>) {
    static TEMPLATE: OnceLock<(Value, Vec<u8>)> = OnceLock::new();
    TEMPLATE.get_or_init(|| {
        let j = |name: &str, parent: Option<usize>, y: f32| Joint {
            name: name.into(),
            parent,
            offset: Vec3::new(0.05, y, 0.0),
            end_site: None,
        };
        let joints = vec![
            j("root", None, 1.0),
            j("a", Some(0), 0.3),
            j("b", Some(1), 0.3),
            j("c", Some(0), -0.4),
        ];
        let rest = vec![
            Quat::IDENTITY,
            Quat::from_rotation_z(0.5),
            Quat::from_rotation_x(-0.3),
            Quat::IDENTITY,
        ];
        let skeleton = Skeleton::with_rest_pose(joints, rest).expect("valid template skeleton");
        let frames = 3;
        let rot = (0..frames * 4)
            .map(|i| Quat::from_rotation_y(0.1 * i as f32))
            .collect();
        let root = (0..frames)
            .map(|t| Vec3::new(0.0, 1.0, 0.1 * t as f32))
            .collect();
        let offsets = (0..frames * 4)
            .map(|i| skeleton.joint(i % 4).offset + Vec3::Y * 0.01 * (i / 4) as f32)
            .collect();
        let clip = Clip::new(4, 30.0, root, rot)
            .and_then(|c| c.with_local_offsets(offsets))
            .expect("valid clip");
        let glb = write_glb(&skeleton, &clip, "t", None, &GltfExportOptions::default())
            .expect("template writes");
        let json_len = u32::from_le_bytes([glb[12], glb[13], glb[14], glb[15]]) as usize;
        let json: Value = serde_json::from_slice(&glb[20..20 + json_len]).expect("template JSON");
        let bin = glb[20 + json_len + 8..].to_vec();
        (json, bin)
    })
}

/// JSON pointers to every value in a document.
fn pointers(v: &Value, at: String, out: &mut Vec<String>) {
    match v {
        Value::Object(map) => map
            .iter()
            .for_each(|(k, x)| pointers(x, format!("{at}/{k}"), out)),
        Value::Array(items) => items
            .iter()
            .enumerate()
            .for_each(|(i, x)| pointers(x, format!("{at}/{i}"), out)),
        _ => {}
    }
    out.push(at);
}

/// Values that tend to break importers.
fn nasty(k: u8) -> Value {
    match k % 20 {
        0 => json!(0),
        1 => json!(1),
        2 => json!(-1),
        3 => json!(2),
        4 => json!(4_294_967_295u64),
        5 => json!(4_294_967_297u64),
        6 => json!(1e39),
        7 => json!(-1e39),
        8 => json!(0.5),
        9 => json!(null),
        10 => json!([]),
        11 => json!({}),
        12 => json!("CUBICSPLINE"),
        13 => json!("STEP"),
        14 => json!([0, 0, 0, 0]),
        15 => json!(5123),
        16 => json!(12),
        17 => json!(1e-30),
        18 => json!("data:application/octet-stream;base64,AAAA"),
        _ => json!(3),
    }
}

fn glb(json: &Value, bin: &[u8]) -> Vec<u8> {
    let mut text = serde_json::to_vec(json).unwrap_or_default();
    while !text.len().is_multiple_of(4) {
        text.push(b' ');
    }
    let mut out = b"glTF".to_vec();
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&((20 + text.len() + 8 + bin.len()) as u32).to_le_bytes());
    out.extend_from_slice(&(text.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&text);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(bin);
    out
}

fn import_and_write_back(bytes: &[u8]) {
    let opts = GltfImportOptions {
        skip_broken_animations: true,
        ..GltfImportOptions::default()
    };
    if let Ok(file) = parse_gltf(bytes, "fuzz.glb", None, &opts) {
        // Whatever is accepted is within the limits every reader checks.
        use inbetween_core::limits;
        assert!(file.skeleton.len() <= limits::MAX_JOINTS);
        let sampled: usize = file.clips.iter().map(|c| c.clip.frames() * c.clip.num_joints()).sum();
        assert!(sampled <= limits::MAX_SAMPLED_FILE, "{sampled} joint-frames");
        for c in file.clips.iter().take(2) {
            let _ = write_glb(
                &file.skeleton,
                &c.clip,
                "again",
                Some(&file),
                &GltfExportOptions::default(),
            );
            let _ = write_glb(
                &file.skeleton,
                &c.clip,
                "bare",
                None,
                &GltfExportOptions::default(),
            );
        }
    }
}

fuzz_target!(|data: &[u8]| {
    let Some((&mode, rest)) = data.split_first() else {
        return;
    };
    if mode % 2 == 0 {
        import_and_write_back(rest);
        return;
    }
    let (json, bin) = template();
    let mut json = json.clone();
    let mut bin = bin.clone();
    let mut paths = Vec::new();
    pointers(&json, String::new(), &mut paths);
    for edit in rest.chunks_exact(3) {
        let (a, b, what) = (edit[0], edit[1], edit[2]);
        if a >= 0xF0 {
            // Rewrite a BIN byte.
            if !bin.is_empty() {
                let at = usize::from(b) * 7 % bin.len();
                bin[at] = what;
            }
            continue;
        }
        let path = &paths[(usize::from(a) << 8 | usize::from(b)) % paths.len()];
        if let Some(slot) = json.pointer_mut(path) {
            *slot = nasty(what);
        }
    }
    import_and_write_back(&glb(&json, &bin));
});
