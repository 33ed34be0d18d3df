//! Real production files: Reallusion's CC_Base rig as iClone users get it (100 joints, twist and
//! share bones listed before or after the next limb bone, a side-less pelvis, a T-pose as frame 0,
//! a root OFFSET that disagrees with its position channels). Each is read as a whole body, the
//! same on both sides and whatever the order of children, mirrors, and stands on the ground.
//!
//! The data is found through `INBETWEEN_DATA` (default `../shared/data` beside the project); the
//! tests skip with a message where it is absent.

#[path = "support/data_dir.rs"]
mod data_dir;

use std::path::PathBuf;

use inbetween_core::anatomy::Anatomy;
use inbetween_core::contacts::lowest_foot_y;
use inbetween_core::fixtures::{children_reversed, reading_by_name};
use inbetween_core::kinematics::fk_clip;
use inbetween_core::mirror::body_mirror_partners;
use inbetween_core::{BodyGroup, Clip, Skeleton};
use inbetween_io::{FloorPlacement, LoadOptions, Motion, load_motion};

fn cc_files() -> Option<Vec<PathBuf>> {
    let dir = match data_dir::existing_data_dir() {
        Ok(d) => d.join("cc_base"),
        Err(why) => {
            eprintln!("{why}");
            return None;
        }
    };
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .ok()?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "bvh"))
        .collect();
    files.sort();
    if files.is_empty() {
        eprintln!("skipping: no BVH files in {}", dir.display());
        return None;
    }
    Some(files)
}

fn load(path: &std::path::Path, floor: FloorPlacement) -> Motion {
    let opts = LoadOptions {
        floor,
        ..LoadOptions::default()
    };
    load_motion(path, &opts).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn anatomy(m: &Motion) -> Anatomy {
    Anatomy::analyse_clip(&m.skeleton, &m.clips[0].clip)
        .unwrap_or_else(|e| panic!("{}: {e}", m.source.display()))
}

#[test]
fn both_sides_are_read_whole_with_real_bone_lengths() {
    let Some(files) = cc_files() else { return };
    for path in &files {
        let m = load(path, FloorPlacement::AsInFile);
        let s = &m.skeleton;
        let a = anatomy(&m);
        let counts = a.group_counts();
        let at = |g: BodyGroup| counts[g.index()];
        assert_eq!(
            (at(BodyGroup::LeftArm), at(BodyGroup::LeftLeg)),
            (at(BodyGroup::RightArm), at(BodyGroup::RightLeg)),
            "{}: groups {counts:?}",
            path.display()
        );
        assert_eq!(counts[1..], [4, 4, 4, 4], "{}", path.display());
        assert_eq!(a.pairs.len(), 8, "{}: pairs {:?}", path.display(), a.pairs);
        for side in ["L", "R"] {
            for bone in ["Thigh", "Calf", "Upperarm", "Forearm", "Clavicle"] {
                let name = format!("CC_Base_{side}_{bone}");
                let j = s.find(&name).unwrap();
                assert!(a.valid[j], "{}: {name} is not sampled", path.display());
                assert!(
                    a.bone_length(j) > 0.1,
                    "{}: {name} is {:.3} m long",
                    path.display(),
                    a.bone_length(j)
                );
            }
        }
        for (l, r) in &a.pairs {
            let (ll, lr) = (a.bone_length(*l), a.bone_length(*r));
            assert!(
                (ll - lr).abs() < 0.01,
                "{}: {} {ll:.3} m, {} {lr:.3} m",
                path.display(),
                s.joint(*l).name,
                s.joint(*r).name
            );
        }
    }
}

/// The reading of a rig with its motion, by joint name.
fn reading(s: &Skeleton, clip: &Clip) -> Vec<String> {
    reading_by_name(s, &Anatomy::analyse_clip(s, clip).unwrap())
}

#[test]
fn the_order_of_children_does_not_change_the_reading() {
    let Some(files) = cc_files() else { return };
    let m = load(&files[0], FloorPlacement::AsInFile);
    let s = &m.skeleton;
    let reversed = children_reversed(s);
    // The same frames with the joints renumbered.
    let clip = &m.clips[0].clip;
    let index: Vec<usize> = (0..s.len())
        .map(|j| s.find(&reversed.joint(j).name).unwrap())
        .collect();
    let poses: Vec<inbetween_core::Pose> = (0..clip.frames().min(10))
        .map(|f| {
            let p = clip.pose(f);
            inbetween_core::Pose {
                root_pos: p.root_pos,
                rot_local: index.iter().map(|&j| p.rot_local[j]).collect(),
            }
        })
        .collect();
    let reordered = Clip::from_poses(&poses, s.len(), clip.fps()).unwrap();
    let first = clip.window(0, poses.len()).unwrap();
    assert_eq!(reading(s, &first), reading(&reversed, &reordered));
}

#[test]
fn the_body_mirrors() {
    let Some(files) = cc_files() else { return };
    for path in &files {
        let m = load(path, FloorPlacement::AsInFile);
        let a = anatomy(&m);
        let partners = body_mirror_partners(&m.skeleton, &a.valid, &a.tails)
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let thigh = m.skeleton.find("CC_Base_L_Thigh").unwrap();
        assert_eq!(
            m.skeleton.joint(partners[thigh]).name,
            "CC_Base_R_Thigh",
            "{}",
            path.display()
        );
    }
}

#[test]
fn the_feet_stand_on_the_ground() {
    let Some(files) = cc_files() else { return };
    for path in &files {
        let as_in_file = load(path, FloorPlacement::AsInFile);
        let m = load(path, FloorPlacement::FromFeet);
        let a = anatomy(&m);
        let lows = lowest_foot_y(&fk_clip(&m.skeleton, &m.clips[0].clip), &a);
        let lowest = lows.iter().copied().fold(f32::INFINITY, f32::min);
        assert!(
            lowest.abs() < 0.03,
            "{}: the feet's lowest point at {lowest:.3} m",
            path.display()
        );
        let floor = m.info.floor.expect("a floor was found");
        let before = lowest_foot_y(
            &fk_clip(&as_in_file.skeleton, &as_in_file.clips[0].clip),
            &a,
        );
        let before_lowest = before.iter().copied().fold(f32::INFINITY, f32::min);
        assert!(
            (before_lowest + floor.raised_by_m - lowest).abs() < 1e-4,
            "{}: raised by {:.3} m",
            path.display(),
            floor.raised_by_m
        );
    }
}
