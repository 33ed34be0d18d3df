//! What one file may cost: the one place that bounds frames, joints, nesting depth, frame rates,
//! resampling and bytes read. Readers check a number here before they allocate for it, and every
//! operation that makes frames from a number (a keyframe file's `frames`, a resample) asks here
//! first, so that a hostile or broken file gets a clear error instead of exhausting memory or
//! coming out silently wrong. Each limit is far above any real capture; each error names what was
//! asked for and the limit.

use thiserror::Error;

/// Frames in one clip: four hours at 120 fps.
pub const MAX_FRAMES: usize = 4 * 3600 * 120;
/// Frames × joints in one clip (a rotation each, 16 bytes: 3.2 GB).
pub const MAX_FRAME_SAMPLES: usize = 200_000_000;
/// Frames × joints one animation stored as key times (glTF) may be sampled into: a file that
/// holds two keys a day apart is small, its sampled clip would not be (about 100 MB of clip).
pub const MAX_SAMPLED_ANIMATION: usize = 4_000_000;
/// The same over all animations of one file (many long animations would take minutes).
pub const MAX_SAMPLED_FILE: usize = 16_000_000;
/// Joints in one skeleton (production rigs with faces, fingers and cloth have about a thousand).
pub const MAX_JOINTS: usize = 10_000;
/// Nesting depth of a hierarchy (a human body is under 40 deep, with fingers and face).
pub const MAX_DEPTH: usize = 1_000;
/// Frame rates a clip may have: one frame a minute to 10,000 per second.
pub const MIN_FPS: f32 = 1.0 / 60.0;
pub const MAX_FPS: f32 = 10_000.0;
/// How many times more frames a resample may make than the clip has.
pub const MAX_RESAMPLE_RATIO: f32 = 64.0;
/// Bytes read for one external buffer or image of a glTF.
pub const MAX_BUFFER_BYTES: u64 = 1 << 30;

/// A file or an operation asked for more than a limit allows.
#[derive(Clone, Debug, Error, PartialEq, Eq)]
#[error("{what}: {asked} asked for, the limit is {limit}")]
pub struct LimitError {
    pub what: &'static str,
    pub asked: String,
    pub limit: String,
}

impl LimitError {
    fn new(what: &'static str, asked: impl ToString, limit: impl ToString) -> Self {
        Self {
            what,
            asked: asked.to_string(),
            limit: limit.to_string(),
        }
    }
}

/// Checks a clip's size before it is made.
pub fn check_frames(frames: usize, joints: usize) -> Result<(), LimitError> {
    if frames > MAX_FRAMES {
        return Err(LimitError::new("frames", frames, MAX_FRAMES));
    }
    let samples = frames.saturating_mul(joints.max(1));
    if samples > MAX_FRAME_SAMPLES {
        return Err(LimitError::new(
            "frames × joints",
            format!("{frames} × {joints}"),
            MAX_FRAME_SAMPLES,
        ));
    }
    Ok(())
}

/// Checks a skeleton's size.
pub fn check_joints(joints: usize) -> Result<(), LimitError> {
    if joints > MAX_JOINTS {
        return Err(LimitError::new("joints", joints, MAX_JOINTS));
    }
    Ok(())
}

/// Checks a hierarchy's nesting depth.
pub fn check_depth(depth: usize) -> Result<(), LimitError> {
    if depth > MAX_DEPTH {
        return Err(LimitError::new("nesting depth", depth, MAX_DEPTH));
    }
    Ok(())
}

/// Checks the declared size of an external buffer before it is read.
pub fn check_buffer_bytes(bytes: u64) -> Result<(), LimitError> {
    if bytes > MAX_BUFFER_BYTES {
        return Err(LimitError::new(
            "buffer byteLength",
            bytes,
            MAX_BUFFER_BYTES,
        ));
    }
    Ok(())
}

/// Checks a frame rate.
pub fn check_fps(fps: f32) -> Result<(), LimitError> {
    if !(MIN_FPS..=MAX_FPS).contains(&fps) {
        return Err(LimitError::new(
            "frame rate",
            format!("{fps} fps"),
            format!("{MIN_FPS:.4} to {MAX_FPS} fps"),
        ));
    }
    Ok(())
}

/// The frame count of `frames` frames at `from_fps` resampled to `to_fps`, once it is known to
/// be within the limits.
pub fn resampled_frames(
    frames: usize,
    joints: usize,
    from_fps: f32,
    to_fps: f32,
) -> Result<usize, LimitError> {
    check_fps(to_fps)?;
    check_fps(from_fps)?;
    if frames == 0 {
        return Ok(0);
    }
    // The count as the resampler has always computed it (in f32), checked in f64 first.
    let duration_secs = (frames - 1) as f32 / from_fps;
    let out = f64::from((duration_secs * to_fps).floor()) + 1.0;
    let ratio = out / frames as f64;
    if !ratio.is_finite() || ratio > f64::from(MAX_RESAMPLE_RATIO) {
        return Err(LimitError::new(
            "resampling",
            format!("{frames} frames at {from_fps} fps to {to_fps} fps ({ratio:.0}× as many)"),
            format!("{MAX_RESAMPLE_RATIO}×"),
        ));
    }
    // `out` is at most 64 × `frames` here: it fits.
    let out = out as usize;
    check_frames(out, joints)?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_limit_names_what_was_asked_and_the_limit() {
        let e = check_frames(1_000_000_000, 20).unwrap_err();
        assert_eq!(
            e.to_string(),
            "frames: 1000000000 asked for, the limit is 1728000"
        );
        assert!(
            check_frames(1_000_000, 300)
                .unwrap_err()
                .to_string()
                .contains("1000000 × 300")
        );
        assert!(check_joints(100_000).is_err() && check_joints(1_000).is_ok());
        assert!(check_depth(100_000).is_err() && check_depth(40).is_ok());
        assert!(
            check_fps(1e-30).is_err() && check_fps(f32::NAN).is_err() && check_fps(30.0).is_ok()
        );
        // A 2-frame clip at 66666.7 s a frame cannot be resampled to 30 fps.
        let e = resampled_frames(2, 20, 1.0 / 66_666.7, 30.0).unwrap_err();
        assert!(e.to_string().contains("frame rate"), "{e}");
        let e = resampled_frames(2, 20, 0.02, 30.0).unwrap_err();
        assert!(e.to_string().contains("resampling"), "{e}");
        // Real resamples pass: 120 → 30, 30 → 120, 25 → 30.
        assert_eq!(resampled_frames(121, 31, 120.0, 30.0), Ok(31));
        assert_eq!(resampled_frames(31, 31, 30.0, 120.0), Ok(121));
        assert_eq!(resampled_frames(26, 31, 25.0, 30.0), Ok(31));
    }
}
