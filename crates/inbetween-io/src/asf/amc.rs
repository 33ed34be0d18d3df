//! AMC text (with its [`AsfSkeleton`]) → a [`Clip`]. Each frame is a number on its own line and
//! then one line per bone: its name and its degrees of freedom in the ASF's `dof` order. A bone's
//! local rotation is `C · M · C⁻¹`, `C` from its `axis` and `M` from its values; the root's
//! values follow `:root order`.

use std::collections::HashMap;

use glam::{DQuat, Quat, Vec3};

use super::skeleton::{AsfSkeleton, RootChannel, axis_rotation, fixed_axes};
use super::{AsfError, quote};
use inbetween_core::Clip;

/// What [`parse_amc`] read.
#[derive(Clone, Debug, PartialEq)]
pub struct AmcMotion {
    /// `None` when the file holds no frames.
    pub clip: Option<Clip>,
    /// Whether angles were radians (`:RADIANS`, or the ASF's `angle rad` without a header).
    pub radians: bool,
    pub warnings: Vec<String>,
}

/// How one bone's values are read.
struct BoneSlot {
    /// Values it takes on a line.
    dofs: usize,
    /// Index of its first value in a frame's values.
    first: usize,
    /// `C` and `C⁻¹` of its `axis`.
    c: DQuat,
    c_inv: DQuat,
}

/// Parses AMC text for `asf`, at `metres_per_unit` and `fps`. `source_name` names it in errors.
pub fn parse_amc(
    text: &str,
    source_name: &str,
    asf: &AsfSkeleton,
    metres_per_unit: f64,
    fps: f32,
) -> Result<AmcMotion, AsfError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let file = source_name;
    if text.trim().is_empty() {
        return Err(AsfError::Empty {
            file: file.to_string(),
            expected: "`:FULLY-SPECIFIED`, `:DEGREES` and frames",
        });
    }
    // Slot 0 is the root; slot i + 1 is bone i (= core joint i + 1).
    let mut slots = Vec::with_capacity(asf.bones.len() + 1);
    let root_c = fixed_axes(asf.root.axis, asf.root.orientation, asf.radians);
    slots.push(BoneSlot {
        dofs: asf.root.order.len(),
        first: 0,
        c: root_c,
        c_inv: root_c.inverse(),
    });
    let mut value_count = asf.root.order.len();
    for b in &asf.bones {
        let c = fixed_axes(b.axis_order, b.axis, asf.radians);
        slots.push(BoneSlot {
            dofs: b.dofs.len(),
            first: value_count,
            c,
            c_inv: c.inverse(),
        });
        value_count += b.dofs.len();
    }
    let names: HashMap<&str, usize> = std::iter::once(("root", 0))
        .chain(
            asf.bones
                .iter()
                .enumerate()
                .map(|(i, b)| (b.name.as_str(), i + 1)),
        )
        .collect();
    let slot_name = |s: usize| if s == 0 { "root" } else { asf.bones[s - 1].name.as_str() };
    let dof_names = |s: usize| -> String {
        if s == 0 {
            asf.root
                .order
                .iter()
                .map(|c| match c {
                    RootChannel::Translation(a) => format!("T{}", a.letter()),
                    RootChannel::Rotation(a) => format!("R{}", a.letter()),
                })
                .collect::<Vec<_>>()
                .join(" ")
        } else {
            asf.bones[s - 1]
                .dofs
                .iter()
                .map(|a| format!("r{}", a.letter().to_ascii_lowercase()))
                .collect::<Vec<_>>()
                .join(" ")
        }
    };

    let mut radians = asf.radians;
    let mut warnings = Vec::new();
    let mut in_header = true;
    // The current frame: its number's text and line, and the line each slot was given on (0: not
    // yet).
    let mut frame: Option<(&str, usize)> = None;
    let mut given_on = vec![0_usize; slots.len()];
    let mut values = vec![0.0_f64; value_count];
    // Slots in the order the previous frame listed them: the next line is nearly always the next
    // of these, so the name is compared with one string instead of looked up.
    let mut hint: Vec<usize> = Vec::with_capacity(slots.len());
    let mut hint_pos = 0;
    let mut learning_order = true;

    let n = asf.bones.len() + 1;
    let size_hint = text.len() / (value_count.max(1) * 8 + 1);
    let mut root_pos: Vec<Vec3> = Vec::with_capacity(size_hint);
    let mut rot_local: Vec<Quat> = Vec::with_capacity(size_hint * n);
    let mut last_frame_number: Option<i64> = None;
    let mut gaps = 0_usize;

    let scale = metres_per_unit;
    let finish_frame = |frame: (&str, usize),
                        given_on: &mut [usize],
                        values: &[f64],
                        radians: bool,
                        root_pos: &mut Vec<Vec3>,
                        rot_local: &mut Vec<Quat>|
     -> Result<(), AsfError> {
        let missing: Vec<String> = given_on
            .iter()
            .enumerate()
            .filter(|&(s, &line)| line == 0 && slots[s].dofs > 0)
            .map(|(s, _)| format!("`{}`", slot_name(s)))
            .collect();
        if !missing.is_empty() {
            return Err(AsfError::TruncatedFrame {
                file: file.to_string(),
                line: frame.1,
                frame: frame.0.to_string(),
                missing,
            });
        }
        // The root: translation plus the preset position, rotations about fixed axes in order.
        let mut pos = asf.root.position;
        let mut m = DQuat::IDENTITY;
        for (k, channel) in asf.root.order.iter().enumerate() {
            let v = values[k];
            match *channel {
                RootChannel::Translation(a) => pos[a.index()] += v,
                RootChannel::Rotation(a) => m = axis_rotation(a, v, radians) * m,
            }
        }
        let p = Vec3::new(
            (pos[0] * scale) as f32,
            (pos[1] * scale) as f32,
            (pos[2] * scale) as f32,
        );
        if !p.is_finite() {
            return Err(AsfError::NonFinite {
                file: file.to_string(),
                line: given_on[0],
                what: "the root's position in metres".into(),
            });
        }
        root_pos.push(p);
        let root = &slots[0];
        rot_local.push((root.c * m * root.c_inv).as_quat());
        for (slot, bone) in slots[1..].iter().zip(&asf.bones) {
            let mut m = DQuat::IDENTITY;
            for (axis, &v) in bone.dofs.iter().zip(&values[slot.first..]) {
                m = axis_rotation(*axis, v, radians) * m;
            }
            rot_local.push((slot.c * m * slot.c_inv).as_quat());
        }
        given_on.fill(0);
        Ok(())
    };

    for (i, raw) in text.split('\n').enumerate() {
        let line = i + 1;
        let mut tokens = raw.split_ascii_whitespace();
        let Some(first) = tokens.next() else {
            continue;
        };
        if first.starts_with('#') {
            continue;
        }
        if first.starts_with(':') {
            if !in_header {
                return Err(AsfError::Syntax {
                    file: file.to_string(),
                    line,
                    expected: "a frame number or a bone line (header keywords come first)".into(),
                    found: quote(first),
                });
            }
            match first.to_ascii_uppercase().as_str() {
                ":FULLY-SPECIFIED" => {}
                ":DEGREES" => radians = false,
                ":RADIANS" => radians = true,
                other => warnings.push(format!("line {line}: ignored the header `{other}`")),
            }
            continue;
        }
        // A frame number: one integer alone on its line.
        let is_number = first.bytes().all(|b| b.is_ascii_digit());
        if is_number && tokens.clone().next().is_none() {
            in_header = false;
            if let Some(done) = frame {
                finish_frame(
                    done,
                    &mut given_on,
                    &values,
                    radians,
                    &mut root_pos,
                    &mut rot_local,
                )?;
                learning_order = false;
                hint_pos = 0;
            }
            let number = first.parse::<i64>().ok();
            if let (Some(prev), Some(now)) = (last_frame_number, number)
                && now != prev + 1
            {
                gaps += 1;
            }
            last_frame_number = number;
            frame = Some((first, line));
            continue;
        }
        if frame.is_none() {
            return Err(AsfError::Syntax {
                file: file.to_string(),
                line,
                expected: "a frame number before the first bone line".into(),
                found: quote(first),
            });
        }
        // Which bone: the one the previous frame had here, else by name.
        let predicted = hint
            .get(hint_pos)
            .copied()
            .filter(|&s| slot_name(s) == first);
        let Some(s) = predicted.or_else(|| names.get(first).copied()) else {
            return Err(AsfError::UnknownBone {
                file: file.to_string(),
                line,
                bone: first.to_string(),
                asf: asf.file.clone(),
            });
        };
        hint_pos += 1;
        if learning_order {
            hint.push(s);
        }
        if given_on[s] != 0 {
            return Err(AsfError::RepeatedBone {
                file: file.to_string(),
                line,
                bone: first.to_string(),
                frame: frame.map_or_else(String::new, |f| f.0.to_string()),
                first_line: given_on[s],
            });
        }
        given_on[s] = line;
        let slot = &slots[s];
        let mut count = 0;
        for token in tokens {
            if count < slot.dofs {
                let value = match token.parse::<f64>() {
                    Ok(v) if v.is_finite() => v,
                    Ok(_) => {
                        return Err(AsfError::NonFinite {
                            file: file.to_string(),
                            line,
                            what: format!("value {} of bone `{first}` ({})", count + 1, quote(token)),
                        });
                    }
                    Err(_) => {
                        return Err(AsfError::Syntax {
                            file: file.to_string(),
                            line,
                            expected: format!("a number for value {} of bone `{first}`", count + 1),
                            found: quote(token),
                        });
                    }
                };
                values[slot.first + count] = value;
            }
            count += 1;
        }
        if count != slot.dofs {
            return Err(AsfError::WrongValueCount {
                file: file.to_string(),
                line,
                bone: first.to_string(),
                expected: slot.dofs,
                found: count,
                dofs: if slot.dofs == 0 {
                    "it has no dof".into()
                } else {
                    dof_names(s)
                },
            });
        }
    }
    if let Some(done) = frame {
        // A frame cut off by the end of the file names the frame's line, and what it lacks.
        finish_frame(
            done,
            &mut given_on,
            &values,
            radians,
            &mut root_pos,
            &mut rot_local,
        )?;
    }
    if gaps > 0 {
        warnings.push(format!(
            "the frame numbers skip or repeat {gaps} time(s); frames are read in file order"
        ));
    }
    let clip = if root_pos.is_empty() {
        None
    } else {
        Some(
            Clip::new(n, fps, root_pos, rot_local).map_err(|source| AsfError::Clip {
                file: file.to_string(),
                source,
            })?,
        )
    };
    Ok(AmcMotion {
        clip,
        radians,
        warnings,
    })
}
