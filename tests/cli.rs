//! The `inbetween` binary end to end on motion this test writes itself: every subcommand runs,
//! writes what it says, and bad input ends in an error message, never a panic.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_inbetween"))
}

fn run(args: &[&str]) -> Output {
    let out = bin().args(args).output().expect("the binary starts");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{args:?} panicked: {stderr}");
    out
}

/// The error output of a run that must have failed.
fn failed(out: Output) -> String {
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!out.status.success(), "should have failed: {stderr}");
    stderr
}

fn ok(args: &[&str]) -> String {
    let out = run(args);
    assert!(
        out.status.success(),
        "{args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// A joint's name and offset.
type Bone = (&'static str, [f32; 3]);

/// A 17-joint humanoid in centimetres, walking-ish for `frames` frames at 30 fps.
fn write_bvh(path: &Path, frames: usize) {
    let mut text = String::from(
        "HIERARCHY\nROOT Hips\n{\n OFFSET 0 90 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n",
    );
    let chains: [(&str, &[Bone]); 5] = [
        (
            "spine",
            &[
                ("Spine", [0.0, 10.0, 0.0]),
                ("Chest", [0.0, 25.0, 0.0]),
                ("Neck", [0.0, 20.0, 0.0]),
                ("Head", [0.0, 10.0, 0.0]),
            ],
        ),
        (
            "larm",
            &[
                ("LeftArm", [18.0, 15.0, 0.0]),
                ("LeftForeArm", [28.0, 0.0, 0.0]),
                ("LeftHand", [25.0, 0.0, 0.0]),
            ],
        ),
        (
            "rarm",
            &[
                ("RightArm", [-18.0, 15.0, 0.0]),
                ("RightForeArm", [-28.0, 0.0, 0.0]),
                ("RightHand", [-25.0, 0.0, 0.0]),
            ],
        ),
        (
            "lleg",
            &[
                ("LeftUpLeg", [10.0, -5.0, 0.0]),
                ("LeftLeg", [0.0, -42.0, 0.0]),
                ("LeftFoot", [0.0, -40.0, 0.0]),
            ],
        ),
        (
            "rleg",
            &[
                ("RightUpLeg", [-10.0, -5.0, 0.0]),
                ("RightLeg", [0.0, -42.0, 0.0]),
                ("RightFoot", [0.0, -40.0, 0.0]),
            ],
        ),
    ];
    let mut channels = 6;
    // The arms hang off the chest: write the spine up to the chest, the arms, then the rest.
    fn joint(text: &mut String, name: &str, o: [f32; 3], depth: usize) {
        let pad = " ".repeat(depth);
        text.push_str(&format!("{pad}JOINT {name}\n{pad}{{\n{pad} OFFSET {} {} {}\n{pad} CHANNELS 3 Zrotation Xrotation Yrotation\n", o[0], o[1], o[2]));
    }
    fn end(text: &mut String, depth: usize) {
        let pad = " ".repeat(depth);
        text.push_str(&format!(
            "{pad}End Site\n{pad}{{\n{pad} OFFSET 0 5 5\n{pad}}}\n"
        ));
    }
    let spine = chains[0].1;
    joint(&mut text, spine[0].0, spine[0].1, 1);
    joint(&mut text, spine[1].0, spine[1].1, 2);
    joint(&mut text, spine[2].0, spine[2].1, 3);
    joint(&mut text, spine[3].0, spine[3].1, 4);
    end(&mut text, 5);
    text.push_str("    }\n   }\n");
    channels += 12;
    for (_, arm) in &chains[1..3] {
        for (d, (name, o)) in arm.iter().enumerate() {
            joint(&mut text, name, *o, 3 + d);
            channels += 3;
        }
        end(&mut text, 6);
        text.push_str("     }\n    }\n   }\n");
    }
    text.push_str("  }\n }\n");
    for (_, leg) in &chains[3..] {
        for (d, (name, o)) in leg.iter().enumerate() {
            joint(&mut text, name, *o, 1 + d);
            channels += 3;
        }
        end(&mut text, 4);
        text.push_str("   }\n  }\n }\n");
    }
    text.push_str("}\n");
    text.push_str(&format!(
        "MOTION\nFrames: {frames}\nFrame Time: 0.0333333\n"
    ));
    for t in 0..frames {
        let s = (t as f32 * 0.2).sin();
        let mut values = vec![t as f32 * 2.0, 90.0, 0.0, 0.0, 0.0, s * 10.0];
        values.extend((6..channels).map(|c| if c % 3 == 1 { s * 30.0 } else { 0.0 }));
        let line: Vec<String> = values.iter().map(|v| format!("{v:.4}")).collect();
        text.push_str(&line.join(" "));
        text.push('\n');
    }
    std::fs::write(path, text).unwrap();
}

#[test]
fn train_all_retarget_and_stage2_options_run_on_tiny_models() {
    let (dir, w, c) = walk_clips("train", 200);
    let p = |name: &str| dir.join(name).display().to_string();
    let train_all = |out: &str, preset2: &str, extra: &[&str]| {
        ok(&tiny_train_all(&c, &w, out, preset2, extra));
    };
    train_all(&p("all"), "tiny", &[]);
    // `train all` augments stage II by default: the skeleton is symmetric, so mirrored clips.
    let meta = std::fs::read_to_string(dir.join("all/stage2/model.json")).unwrap();
    assert!(
        meta.contains("+warp0.8-1.25+") && meta.contains("+mirror"),
        "{meta}"
    );
    // ... and with the default recipe's foot-contact term.
    let weight = format!(
        "\"skate_weight\": {:?}",
        inbetween_learn::recipe::SKATE_WEIGHT2
    );
    assert!(meta.contains(&weight), "{meta}");
    // ... its FK weight, and the floors it fills with, kept with the model.
    let fk = format!("\"fk_weight\": {:?}", inbetween_learn::recipe::FK_WEIGHT2);
    assert!(meta.contains(&fk), "{meta}");
    let doubt = format!(
        "\"doubt_floor\": \"{}\"",
        inbetween_learn::recipe::doubt_floor()
    );
    assert!(meta.contains(&doubt), "{meta}");
    assert!(meta.contains("\"floor_at_cubic\": \"off\""), "{meta}");
    train_all(&p("plain"), "tiny", &["--no-augment"]);
    let meta = std::fs::read_to_string(dir.join("plain/stage2/model.json")).unwrap();
    assert!(meta.contains("\"preset\": \"tiny+skate"), "{meta}");
    assert!(
        !meta.contains("+warp") && !meta.contains("+mirror"),
        "{meta}"
    );
    // A residual stage-II preset trains one model, on the blend base (the default recipe).
    // With both extra loss terms, which reach each stage's configuration.
    train_all(
        &p("one"),
        "tiny-delta",
        &[
            "--self-rebuild-weight",
            "1",
            "--copied-pose-weight",
            "0.5",
            "--skate-weight",
            "2",
        ],
    );
    let one = std::fs::read_to_string(dir.join("one/stage2/model.json")).unwrap();
    assert!(one.contains("\"preset\": \"tiny-delta+blend"), "{one}");
    assert!(one.contains("\"skate_weight\": 2.0"), "{one}");
    let first = std::fs::read_to_string(dir.join("one/stage1/model.json")).unwrap();
    assert!(first.contains("\"self_rebuild_weight\": 1.0"), "{first}");
    assert!(first.contains("\"copied_pose_weight\": 0.5"), "{first}");
    assert!(first.contains("+self+copied"), "{first}");
    assert!(!dir.join("one/stage2/members").exists());
    // `--ensemble` (the earlier recipe) trains a second model on the blend base, stored as a
    // member of the first once finished; the pair fills as one model.
    train_all(&p("delta"), "tiny-delta", &["--ensemble"]);
    let member =
        std::fs::read_to_string(dir.join("delta/stage2/members/blend/model.json")).unwrap();
    assert!(
        member.contains("\"preset\": \"tiny-delta+blend"),
        "{member}"
    );
    assert!(!dir.join("delta/stage2-blend").exists());
    let first = std::fs::read_to_string(dir.join("delta/stage2/model.json")).unwrap();
    assert!(
        first.contains("\"preset\": \"tiny-delta+logkeys"),
        "{first}"
    );
    // It averages two corrections of a base curve: a preset that predicts the motion itself
    // is refused before anything trains.
    let refused = run(&tiny_train_all(
        &c,
        &w,
        &p("refused"),
        "tiny",
        &["--ensemble"],
    ));
    let err = failed(refused);
    assert!(
        err.contains("--ensemble") && err.contains("residual"),
        "{err}"
    );
    assert!(!dir.join("refused/stage1").exists(), "nothing was trained");
    ok(&[
        "interpolate",
        &w,
        "--every",
        "5",
        "--method",
        "pcmrl",
        "--model",
        &p("delta/stage2"),
        "-o",
        &p("ensemble.bvh"),
    ]);

    let s1 = p("all/stage1");
    ok(&[
        "train",
        "stage2",
        "--stage1",
        &s1,
        "--source",
        &c,
        "--preset",
        "tiny",
        "--steps",
        "2",
        "--key-count",
        "log-uniform",
        "--key-layout",
        "mixed",
        "--moved-by",
        "copy",
        "--out",
        &p("logkeys"),
    ]);
    let meta = std::fs::read_to_string(dir.join("logkeys/model.json")).unwrap();
    assert!(meta.contains("+copy"), "{meta}");
    assert!(meta.contains("\"key_count\": \"log-uniform\""), "{meta}");
    assert!(meta.contains("\"key_layout\": \"mixed\""), "{meta}");
    assert!(meta.contains("+logkeys+evenkeys"), "{meta}");
    // Training records the keys its doubt holds out beside its floors, and `interpolate` says
    // once what the floors did, from the report of the fill it made.
    assert!(meta.contains("\"held_out\": \"every-other-key\""), "{meta}");
    let out = run(&[
        "interpolate",
        &w,
        "--every",
        "5",
        "--method",
        "pcmrl",
        "--model",
        &p("logkeys"),
        "-o",
        &p("logkeys.bvh"),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert_eq!(
        stderr.matches("PC-MRL's floors at cubic").count(),
        1,
        "{stderr}"
    );
    assert!(!stderr.contains(" of 0 intervals"), "{stderr}");
    // The cubic base is for a residual preset: the tiny one predicts the motion itself.
    let out = run(&[
        "train",
        "stage2",
        "--stage1",
        &s1,
        "--source",
        &c,
        "--preset",
        "tiny",
        "--steps",
        "2",
        "--base",
        "cubic",
        "--out",
        &p("cubic"),
    ]);
    let err = failed(out);
    assert!(err.contains("--base cubic"), "{err}");

    let report = ok(&[
        "retarget",
        "--model",
        &s1,
        &w,
        "-o",
        &p("refined.bvh"),
        "--refine",
        "3",
        "--refine-torso",
        "--match-height",
        "--compare",
        &w,
    ]);
    assert!(
        report.contains("decoder: mean") && report.contains("source: mean"),
        "{report}"
    );
    // Holding the torso is part of a refinement: without steps it is an error, not ignored.
    let err = failed(run(&[
        "retarget",
        "--model",
        &s1,
        &w,
        "-o",
        &p("unrefined.bvh"),
        "--refine-torso",
    ]));
    assert!(err.contains("--refine N"), "{err}");
    assert!(ok(&["inspect", &p("refined.bvh")]).contains("joints:      17"));
    // The naive baseline as a clip (copy by joint name), at 30 fps like the decoder's output.
    ok(&[
        "retarget",
        "--model",
        &s1,
        &w,
        "-o",
        &p("naive.bvh"),
        "--naive",
    ]);
    let naive = ok(&["inspect", &p("naive.bvh")]);
    assert!(
        naive.contains("joints:      17") && naive.contains("30"),
        "{naive}"
    );
    // The role-based copy: a clip of its own skeleton comes back as it went in.
    let report = ok(&[
        "retarget",
        "--model",
        &s1,
        &w,
        "-o",
        &p("copy.bvh"),
        "--copy",
        "--compare",
        &w,
    ]);
    let copy_line = report
        .lines()
        .find(|l| l.trim_start().starts_with("copy: mean"))
        .unwrap_or_else(|| panic!("{report}"));
    assert!(copy_line.contains("mean 0.00 cm"), "{report}");
    assert!(ok(&["inspect", &p("copy.bvh")]).contains("joints:      17"));
}

#[test]
fn train_all_reads_the_target_with_a_body_map_and_its_models_keep_it() {
    let (dir, w, c) = walk_clips("train-map", 120);
    let p = |name: &str| dir.join(name).display().to_string();
    ok(&["inspect", &w, "--body-map-out", &p("map.json")]);
    ok(&["inspect", "default", "--body-map-out", &p("other.json")]);
    let train =
        |map: &str, out: &str| run(&tiny_train_all(&c, &w, out, "tiny", &["--body-map", map]));
    // A map of another skeleton: refused with both fingerprints, nothing trained.
    let refused = train(&p("other.json"), &p("wrong"));
    let err = failed(refused);
    assert!(err.contains("body map was made for skeleton"), "{err}");
    assert!(!dir.join("wrong/stage1/model.json").exists());
    // Its own map: both stages record it, and the models read the skeleton with it.
    assert!(train(&p("map.json"), &p("mapped")).status.success());
    for stage in ["stage1", "stage2"] {
        let meta =
            std::fs::read_to_string(dir.join("mapped").join(stage).join("model.json")).unwrap();
        assert!(meta.contains("\"body_map\""), "{stage}: {meta}");
    }
    ok(&[
        "interpolate",
        &w,
        "--every",
        "5",
        "--method",
        "pcmrl",
        "--model",
        &p("mapped/stage2"),
        "-o",
        &p("mapped.bvh"),
    ]);
    // The source read with its own body map; one of another skeleton is refused.
    let moved = p("moved.bvh");
    let stage1 = p("mapped/stage1");
    let retarget = |map: &str| {
        run(&[
            "retarget",
            "--model",
            &stage1,
            &w,
            "--body-map",
            map,
            "-o",
            &moved,
        ])
    };
    assert!(retarget(&p("map.json")).status.success());
    let refused = retarget(&p("other.json"));
    let err = failed(refused);
    assert!(err.contains("source skeleton's body map"), "{err}");

    // `interpolate` and `eval` read the feet from the map; another skeleton's map is refused.
    let filled = p("contacts.bvh");
    let interpolate = |map: &str| {
        run(&[
            "interpolate",
            &w,
            "--every",
            "10",
            "--method",
            "cubic",
            "--contacts",
            "auto",
            "--body-map",
            map,
            "-o",
            &filled,
        ])
    };
    assert!(interpolate(&p("map.json")).status.success());
    let refused = interpolate(&p("other.json"));
    let err = failed(refused);
    assert!(err.contains("body map was made for skeleton"), "{err}");
    let long = dir.join("long.bvh");
    write_bvh(&long, 140);
    let long = long.display().to_string();
    let eval = |map: &str| {
        run(&[
            "eval",
            "--clips",
            &long,
            "--windows",
            "2",
            "--gaps",
            "5",
            "--method",
            "lerp",
            "--contacts",
            "--body-map",
            map,
        ])
    };
    let scored = eval(&p("map.json"));
    let table = String::from_utf8_lossy(&scored.stdout);
    assert!(
        scored.status.success() && table.contains("lerp+contacts"),
        "{table}{}",
        String::from_utf8_lossy(&scored.stderr)
    );
    let refused = eval(&p("other.json"));
    let err = failed(refused);
    assert!(err.contains("none of the clips has it"), "{err}");
}

#[test]
fn train_reads_sources_with_their_body_maps() {
    let (dir, w, c) = walk_clips("train-source-map", 120);
    let p = |name: &str| dir.join(name).display().to_string();
    ok(&["inspect", &w, "--body-map-out", &p("map.json")]);
    ok(&["inspect", "default", "--body-map-out", &p("other.json")]);
    // The same map with a hips joint the skeleton lacks: the source is read with it, so it
    // cannot be read, and nothing is left to train on.
    let map = std::fs::read_to_string(dir.join("map.json")).unwrap();
    let hips = serde_json::from_str::<serde_json::Value>(&map).unwrap()["hips"]
        .as_str()
        .unwrap()
        .to_string();
    std::fs::write(
        dir.join("bad.json"),
        map.replace(&format!("\"{hips}\""), "\"NoSuchJoint\""),
    )
    .unwrap();
    let train = |map: &str, out: &str| {
        run(&tiny_train_all(
            &c,
            "default",
            out,
            "tiny",
            &["--source-body-map", map],
        ))
    };
    let bad = train(&p("bad.json"), &p("bad"));
    let err = failed(bad);
    assert!(err.contains("NoSuchJoint"), "{err}");
    let other = train(&p("other.json"), &p("other"));
    let err = failed(other);
    assert!(err.contains("no source has it"), "{err}");
    let good = train(&p("map.json"), &p("good"));
    assert!(
        good.status.success(),
        "{}",
        String::from_utf8_lossy(&good.stderr)
    );
    assert!(dir.join("good/stage2/model.json").exists());
}

#[test]
fn both_stages_train_onto_production_rigs_and_fill_them() {
    // CC_Base (100 joints, thighs under a pelvis beside the spine, twist and share bones, face,
    // toes) and UE5 Manny (ik_ chains under the root, twist bones), written from the zoo's
    // hierarchies, as targets of `train all` from another skeleton's clip; then a PC-MRL fill.
    use inbetween_core::fixtures::zoo;
    let (dir, _, c) = walk_clips("train-rigs", 120);
    for (name, skeleton) in [("cc_base", zoo::cc_base(true)), ("ue5", zoo::ue5_manny())] {
        let n = skeleton.len();
        let frames = 24;
        let root = (0..frames)
            .map(|t| glam::Vec3::new(0.0, 1.0, 0.02 * t as f32))
            .collect();
        let rot = vec![glam::Quat::IDENTITY; n * frames];
        let clip = inbetween_core::Clip::new(n, 30.0, root, rot).expect("clip");
        let target = dir.join(format!("{name}.bvh"));
        inbetween_io::save_motion(&target, &skeleton, &clip, name, None).expect("write");
        let (t, out) = (
            target.display().to_string(),
            dir.join(name).display().to_string(),
        );
        ok(&tiny_train_all(&c, &t, &out, "tiny-delta", &[]));
        let filled = dir.join(format!("{name}-filled.bvh")).display().to_string();
        let model = format!("{out}/stage2");
        ok(&[
            "interpolate",
            &t,
            "--every",
            "8",
            "--method",
            "pcmrl",
            "--model",
            &model,
            "-o",
            &filled,
        ]);
        let summary = ok(&["inspect", &filled]);
        assert!(
            summary.contains(&format!("joints:      {n} ")),
            "{name}: {summary}"
        );
    }
    // `eval --stage1 --save-moved`: the clips as moved and scored, saved once, give the same
    // figures on the same windows when scored again without the stage-I model.
    let long = dir.join("long.bvh");
    write_bvh(&long, 140);
    let (long, moved) = (long.display().to_string(), dir.join("moved"));
    let m = moved.display().to_string();
    let s1 = dir.join("cc_base/stage1").display().to_string();
    let eval = |clips: &str, json: &str, extra: &[&str]| {
        let mut args = vec![
            "eval",
            "--clips",
            clips,
            "--windows",
            "3",
            "--gaps",
            "5,15",
            "--method",
            "lerp",
            "--json",
            json,
        ];
        args.extend(extra);
        run(&args)
    };
    let (first, again) = (p_of(&dir, "first.json"), p_of(&dir, "again.json"));
    // `--method lerp` with a model scores the model too.
    let s2 = dir.join("cc_base/stage2").display().to_string();
    let out = eval(
        &long,
        &first,
        &["--stage1", &s1, "--save-moved", &m, "--model", &s2],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let saved = moved.join("0000-long.bvh");
    assert!(
        ok(&["inspect", &saved.display().to_string()]).contains("joints:      100 "),
        "the clip is saved on stage I's target"
    );
    let out = eval(&m, &again, &["--model", &s2, "--doubt-floor", "0.5:1"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(
        table.contains("pcmrl~doubt=0.5:1") && table.contains("mean share of cubic"),
        "{table}"
    );
    let read = |path: &str| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
    };
    let (a, b) = (read(&first), read(&again));
    let (a, b) = (a["rows"].as_array().unwrap(), b["rows"].as_array().unwrap());
    assert_eq!(a.len(), 4, "lerp and pcmrl at two gaps: {a:?}");
    assert_eq!(b.len(), 6, "and pcmrl with the doubt floor: {b:?}");
    // The saved clips go through Euler angles in f32 and BVH text, so the figures agree to 1e-3
    // relative (NPSS, a spectral measure, once moved by 1.2e-4 on this tiny clip).
    for (a, b) in a.iter().zip(b) {
        for metric in ["l2p", "l2q", "npss"] {
            let (x, y) = (a[metric].as_f64().unwrap(), b[metric].as_f64().unwrap());
            assert!(
                (x - y).abs() <= 1e-3 * x.abs().max(1e-3),
                "{metric}: {x} vs {y}"
            );
        }
    }
    // A folder that already holds clips would mix two runs: refused, and left as it was.
    let err = failed(eval(&long, &first, &["--stage1", &s1, "--save-moved", &m]));
    assert!(err.contains("not empty"), "{err}");
    assert_eq!(std::fs::read_dir(&moved).unwrap().count(), 1);
    // `--moved-by copy`: the role-based copy instead of stage I, the clip on the same target.
    let copied = dir.join("copied").display().to_string();
    let copied_json = p_of(&dir, "copied.json");
    let out = eval(
        &long,
        &copied_json,
        &[
            "--stage1",
            &s1,
            "--moved-by",
            "copy",
            "--save-moved",
            &copied,
        ],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let saved = Path::new(&copied).join("0000-long.bvh");
    assert!(ok(&["inspect", &saved.display().to_string()]).contains("joints:      100 "));
    assert_ne!(
        std::fs::read_to_string(&saved).unwrap(),
        std::fs::read_to_string(moved.join("0000-long.bvh")).unwrap(),
        "the copy is not stage I's output"
    );
}

fn p_of(dir: &Path, name: &str) -> String {
    dir.join(name).display().to_string()
}

/// `train all` from `source` onto `target` into `out`: tiny presets (stage II `preset2`), two
/// steps each, then `extra`.
fn tiny_train_all<'a>(
    source: &'a str,
    target: &'a str,
    out: &'a str,
    preset2: &'a str,
    extra: &[&'a str],
) -> Vec<&'a str> {
    let mut args = vec![
        "train",
        "all",
        "--source",
        source,
        "--target",
        target,
        "--out",
        out,
        "--preset1",
        "tiny",
        "--preset2",
        preset2,
        "--steps1",
        "2",
        "--steps2",
        "2",
    ];
    args.extend(extra);
    args
}

/// A temporary folder with `clips/walk.bvh` (`frames` frames): the folder, the walk and the
/// clips folder, the last two as arguments.
fn walk_clips(name: &str, frames: usize) -> (PathBuf, String, String) {
    let dir = temp_dir(name);
    let clips = dir.join("clips");
    std::fs::create_dir_all(&clips).unwrap();
    let walk = clips.join("walk.bvh");
    write_bvh(&walk, frames);
    let (w, c) = (walk.display().to_string(), clips.display().to_string());
    (dir, w, c)
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("inbetween-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn every_subcommand_runs_on_generated_motion() {
    let dir = temp_dir("all");
    let clips = dir.join("clips");
    std::fs::create_dir_all(&clips).unwrap();
    let walk = clips.join("walk.bvh");
    write_bvh(&walk, 200);
    write_bvh(&clips.join("short.bvh"), 40);
    let p = |name: &str| dir.join(name).display().to_string();
    let w = walk.display().to_string();

    let report = ok(&["inspect", &w]);
    assert!(report.contains("joints:      17 (17 valid)"), "{report}");
    assert!(report.contains("units:       cm"), "{report}");
    assert!(report.contains("left arm 3"), "{report}");

    ok(&[
        "interpolate",
        &w,
        "--every",
        "10",
        "--method",
        "lerp",
        "-o",
        &p("lerp.bvh"),
    ]);
    assert!(ok(&["inspect", &p("lerp.bvh")]).contains("200 frames at 30 fps"));

    let keys = r#"{"fps": 30, "frames": 60, "keys": [
        {"frame": 0, "root_position": [0, 0.9, 0], "rotations": {}},
        {"frame": 59, "root_position": [1, 0.9, 0], "rotations": {"LeftArm": [0.7071, 0, 0, 0.7071]}}]}"#;
    std::fs::write(dir.join("keys.json"), keys).unwrap();
    ok(&[
        "interpolate",
        &w,
        "--keys",
        &p("keys.json"),
        "--method",
        "cubic",
        "-o",
        &p("keys.glb"),
    ]);
    assert!(ok(&["inspect", &p("keys.glb")]).contains("60 frames at 30 fps"));

    ok(&["convert", &w, &p("walk.glb")]);
    ok(&["convert", &p("walk.glb"), &p("back.bvh")]);
    assert!(ok(&["inspect", &p("back.bvh")]).contains("joints:      17"));

    let json = p("eval.json");
    let table = ok(&[
        "eval",
        "--clips",
        &clips.display().to_string(),
        "--windows",
        "8",
        "--json",
        &json,
    ]);
    assert!(
        table.contains("lerp") && table.contains("cubic") && table.contains("gap 30"),
        "{table}"
    );
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(report["windows"].as_array().map(Vec::len), Some(8));
    assert_eq!(report["windows"][0]["metres_per_unit"], 0.01);
}

#[test]
fn bad_input_is_an_error_message() {
    let dir = temp_dir("bad");
    let garbage = dir.join("garbage.bvh");
    std::fs::write(&garbage, [0xff, 0x00, 0x13, 0x37]).unwrap();
    let truncated = dir.join("truncated.glb");
    std::fs::write(&truncated, b"glTF\x02\x00\x00\x00").unwrap();
    let keys = dir.join("keys.json");
    std::fs::write(&keys, r#"{"fps": 30, "frames": 10, "keys": [{"frame": 12, "root_position": [0,0,0], "rotations": {}}]}"#).unwrap();
    let walk = dir.join("walk.bvh");
    write_bvh(&walk, 20);
    let g = garbage.display().to_string();
    let w = walk.display().to_string();
    let stage2_with = |flag: &str, value: &str| -> Vec<String> {
        [
            "train",
            "stage2",
            "--stage1",
            &dir.join("no-stage1").display().to_string(),
            "--source",
            &w,
            flag,
            value,
            "--out",
            &dir.join("s2").display().to_string(),
        ]
        .map(String::from)
        .to_vec()
    };
    let cases: [Vec<String>; 11] = [
        vec!["inspect".into(), g.clone()],
        vec!["inspect".into(), truncated.display().to_string()],
        vec![
            "inspect".into(),
            dir.join("missing.bvh").display().to_string(),
        ],
        vec![
            "convert".into(),
            walk.display().to_string(),
            dir.join("out.txt").display().to_string(),
        ],
        vec![
            "interpolate".into(),
            walk.display().to_string(),
            "--keys".into(),
            keys.display().to_string(),
            "-o".into(),
            dir.join("o.bvh").display().to_string(),
        ],
        [
            "train",
            "stage1",
            "--source",
            &w,
            "--target",
            &w,
            "--preset",
            "tiny",
            "--self-rebuild-weight=-1",
            "--out",
            &dir.join("s1").display().to_string(),
        ]
        .map(String::from)
        .to_vec(),
        [
            "train",
            "all",
            "--source",
            &w,
            "--target",
            &w,
            "--skate-weight=-1",
            "--out",
            &dir.join("all").display().to_string(),
        ]
        .map(String::from)
        .to_vec(),
        [
            "train",
            "all",
            "--source",
            &w,
            "--target",
            &w,
            "--budget",
            "weekend",
            "--out",
            &dir.join("all").display().to_string(),
        ]
        .map(String::from)
        .to_vec(),
        // The study's axes are checked before stage I loads.
        stage2_with("--dropout", "1.5"),
        stage2_with("--width", "30"),
        stage2_with("--fk-weight", "NaN"),
    ];
    for args in &cases {
        let refs: Vec<&str> = args.iter().map(String::as_str).collect();
        let stderr = failed(run(&refs));
        assert!(stderr.starts_with("error: "), "{args:?}: {stderr}");
    }
    let budget = failed(run(&cases[7]
        .iter()
        .map(String::as_str)
        .collect::<Vec<_>>()));
    assert!(
        budget.contains("expected quick, standard or long"),
        "{budget}"
    );
    for (case, words) in [
        (8, "--dropout 1.5: expected"),
        (9, "--width 30: expected"),
        (10, "--fk-weight NaN: expected"),
    ] {
        let refs: Vec<&str> = cases[case].iter().map(String::as_str).collect();
        let stderr = failed(run(&refs));
        assert!(stderr.contains(words), "{stderr}");
    }
}

#[test]
fn the_bundled_character_and_projects_are_inputs_and_models_are_listed() {
    let dir = temp_dir("default");
    let models = ok(&["models"]);
    assert!(
        models.contains("TARGET") && models.contains("bundled"),
        "{models}"
    );
    // `default` is the bundled character, with its own keys.
    let summary = ok(&["inspect", "default"]);
    assert!(
        summary.contains("joints") || summary.contains("Joints"),
        "{summary}"
    );
    let filled = dir.join("default.bvh");
    let p = |x: &Path| x.display().to_string();
    ok(&[
        "interpolate",
        "default",
        "--method",
        "pcmrl",
        "-o",
        &p(&filled),
    ]);
    assert!(
        std::fs::read_to_string(&filled)
            .expect("written")
            .starts_with("HIERARCHY")
    );
    // A project (as the editor saves it) is an input too: its keys are used.
    let project = dir.join("walk.inbetween.json");
    let bvh = dir.join("walk.bvh");
    write_bvh(&bvh, 40);
    std::fs::write(
        &project,
        serde_json::json!({
            "format": "inbetween-project-v1",
            "name": "walk",
            "source": null,
            "skeleton": { "joints": [["Root", null, [0.0, 1.0, 0.0], [0.0, 0.1, 0.0]]], "rest_rot_local": [[0.0, 0.0, 0.0, 1.0]] },
            "interpolator": "lerp",
            "keys": { "fps": 30.0, "frames": 10, "keys": [
                { "frame": 0, "root_position": [0.0, 1.0, 0.0], "rotations": {} },
                { "frame": 9, "root_position": [0.9, 1.0, 0.0], "rotations": {} }
            ] }
        })
        .to_string(),
    )
    .expect("project");
    let out = dir.join("from_project.bvh");
    let stderr = String::from_utf8_lossy(
        &run(&[
            "interpolate",
            &p(&project),
            "--method",
            "lerp",
            "-o",
            &p(&out),
        ])
        .stderr,
    )
    .into_owned();
    assert!(out.exists(), "{stderr}");
    assert!(stderr.contains("2 keys, 10 frames"), "{stderr}");
    // A clip without keys of its own still needs --keys or --every.
    let none = run(&["interpolate", &p(&bvh), "-o", &p(&dir.join("x.bvh"))]);
    assert!(failed(none).contains("--every"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn interpolate_honours_method_to_next_and_partial_keys() {
    let dir = temp_dir("keys");
    let bvh = dir.join("walk.bvh");
    write_bvh(&bvh, 40);
    let p = |x: &Path| x.display().to_string();
    // Hold from 0 to 10; frame 10 keys the left arm only; cubic (the default) from 10 to 20.
    let keys = r#"{"fps": 30, "frames": 21, "keys": [
        {"frame": 0, "root_position": [0, 0.9, 0], "method_to_next": "hold"},
        {"frame": 10, "partial": true, "kind": "breakdown", "rotations": {"LeftArm": [0.7071068, 0, 0, 0.7071068]}},
        {"frame": 20, "root_position": [2, 0.9, 0]}]}"#;
    let json = dir.join("keys.json");
    std::fs::write(&json, keys).unwrap();
    let out = dir.join("mixed.bvh");
    let run_out = run(&["interpolate", &p(&bvh), "--keys", &p(&json), "-o", &p(&out)]);
    let stderr = String::from_utf8_lossy(&run_out.stderr).into_owned();
    assert!(run_out.status.success(), "{stderr}");
    assert!(stderr.contains("filled by cubic + hold"), "{stderr}");

    let motion = inbetween_io::load_motion(&out, &inbetween_io::LoadOptions::default()).unwrap();
    let clip = &motion.selected_clip(None).unwrap().clip;
    assert_eq!(clip.frames(), 21);
    let root = clip.root_positions();
    let arm = motion.skeleton.find("LeftArm").unwrap();
    // The root is not keyed at 10: completed from its own keys on a hold interval.
    for (t, r) in root.iter().enumerate().take(11).skip(1) {
        assert_eq!(*r, root[0], "frame {t}");
    }
    for t in 1..10 {
        let q = clip.frame_rotations(t)[arm];
        assert_eq!(q, clip.frame_rotations(0)[arm], "held at {t}");
    }
    let keyed = glam::Quat::from_rotation_z(std::f32::consts::FRAC_PI_2);
    assert!(clip.frame_rotations(10)[arm].angle_between(keyed) < 1e-2);
    assert!(
        root[15].x > root[10].x && root[15].x < root[20].x,
        "cubic after 10"
    );

    // A method the program does not know is an error naming it; PC-MRL asked for by one
    // interval needs a model like `--method pcmrl` does.
    std::fs::write(&json, keys.replace("\"hold\"", "\"spline\"")).unwrap();
    let bad = run(&["interpolate", &p(&bvh), "--keys", &p(&json), "-o", &p(&out)]);
    let stderr = failed(bad);
    assert!(
        stderr.contains("`spline`, which is not a fill method"),
        "{stderr}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn interpolate_honours_tangents_in_the_keys() {
    let dir = temp_dir("tangents");
    let bvh = dir.join("walk.bvh");
    write_bvh(&bvh, 40);
    let p = |x: &Path| x.display().to_string();
    let keys = |middle: &str| {
        format!(
            r#"{{"fps": 30, "frames": 21, "keys": [
        {{"frame": 0, "root_position": [0, 0.9, 0]}},
        {{"frame": 10, "root_position": [1, 1.5, 0],
          "rotations": {{"LeftArm": [0.7071068, 0, 0, 0.7071068]}}{middle}}},
        {{"frame": 20, "root_position": [2, 0.9, 0.5]}}]}}"#
        )
    };
    let fill = |name: &str, middle: &str| {
        let json = dir.join(format!("{name}.json"));
        std::fs::write(&json, keys(middle)).unwrap();
        let out = dir.join(format!("{name}.bvh"));
        let run_out = run(&["interpolate", &p(&bvh), "--keys", &p(&json), "-o", &p(&out)]);
        assert!(
            run_out.status.success(),
            "{}",
            String::from_utf8_lossy(&run_out.stderr)
        );
        let motion =
            inbetween_io::load_motion(&out, &inbetween_io::LoadOptions::default()).unwrap();
        let arm = motion.skeleton.find("LeftArm").unwrap();
        let clip = motion.selected_clip(None).unwrap().clip.clone();
        (std::fs::read_to_string(&out).unwrap(), clip, arm)
    };
    let (auto, auto_clip, arm) = fill("auto", "");
    // Auto said out loud is the fill without tangents, byte for byte.
    let (said, _, _) = fill("said", r#", "tangent": "auto""#);
    assert_eq!(said, auto);
    // Flat: the root eases into and out of frame 10 (at the top of the arc either way, but
    // the sideways motion stops there too).
    let (flat, flat_clip, _) = fill("flat", r#", "tangent": "flat""#);
    assert_ne!(flat, auto);
    let step = |c: &inbetween_core::Clip, t: usize| {
        (c.root_positions()[t] - c.root_positions()[10]).length()
    };
    for t in [9, 11] {
        assert!(step(&flat_clip, t) < step(&auto_clip, t) * 0.5, "frame {t}");
    }
    // A free tangent of the arm turns it about that axis through the key (measured over two
    // whole frames, so only roughly at that rate; the core tests the rate exactly). Auto
    // turns it hardly at all there: the arm comes from rest and goes back to it.
    let (_, free_clip, _) = fill("free", r#", "free_tangents": {"LeftArm": [0, 0.3, 0]}"#);
    let rate = |c: &inbetween_core::Clip| {
        (c.frame_rotations(9)[arm].conjugate() * c.frame_rotations(11)[arm]).to_scaled_axis() / 2.0
    };
    let (free, auto) = (rate(&free_clip), rate(&auto_clip));
    assert!(
        free.y > 0.2 && free.x.abs() < 0.03 && free.z.abs() < 0.03,
        "{free}"
    );
    assert!(auto.length() < 0.05, "{auto}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn interpolate_with_contacts_auto_and_a_contacts_file_for_another_skeleton() {
    let dir = temp_dir("contacts");
    let walk = dir.join("walk.bvh");
    write_bvh(&walk, 60);
    let w = walk.to_string_lossy().into_owned();
    let out = dir.join("held.bvh");
    let run_out = run(&[
        "interpolate",
        &w,
        "--every",
        "10",
        "--method",
        "cubic",
        "--contacts",
        "auto",
        "-o",
        &out.to_string_lossy(),
    ]);
    assert!(
        run_out.status.success(),
        "{}",
        String::from_utf8_lossy(&run_out.stderr)
    );
    assert!(
        String::from_utf8_lossy(&run_out.stderr).contains("+contacts"),
        "the method is named with its contact pass"
    );
    assert!(out.is_file());
    // Pins for another skeleton: refused before any fill, naming both fingerprints.
    let pins = dir.join("pins.json");
    std::fs::write(
        &pins,
        r#"{ "skeleton": "0000000000000000", "pins": [ { "joint": "LeftFoot", "start": 0, "end": 5 } ] }"#,
    )
    .expect("write");
    let bad = run(&[
        "interpolate",
        &w,
        "--every",
        "10",
        "--contacts",
        &pins.to_string_lossy(),
        "-o",
        &dir.join("bad.bvh").to_string_lossy(),
    ]);
    let err = failed(bad);
    assert!(
        err.contains("0000000000000000") && err.contains("skeleton"),
        "{err}"
    );
    assert!(!dir.join("bad.bvh").exists(), "nothing is written");
}

/// `--device`: an unknown name is refused by name, and without a GPU backend built (`wgpu`
/// feature) the GPU is an error that says how to get one, also from `INBETWEEN_DEVICE`.
#[test]
fn a_device_that_cannot_be_had_is_an_error_message() {
    let dir = temp_dir("device");
    let walk = dir.join("walk.bvh");
    write_bvh(&walk, 20);
    let w = walk.display().to_string();
    let o = dir.join("o.bvh").display().to_string();
    let fill = ["interpolate", &w, "--every", "5", "--method", "pcmrl"];
    let out = run(&[
        &fill[..],
        &["--model", "default", "--device", "cuda", "-o", &o],
    ]
    .concat());
    let stderr = failed(out);
    assert!(
        stderr.contains("cuda") && stderr.contains("cpu or wgpu"),
        "{stderr}"
    );
    if cfg!(feature = "wgpu") {
        return;
    }
    let model = dir.join("model");
    let out = run(&[
        &fill[..],
        &[
            "--model",
            &model.display().to_string(),
            "--device",
            "wgpu",
            "-o",
            &o,
        ],
    ]
    .concat());
    let stderr = failed(out);
    // The device is asked for before the (missing) model folder.
    assert!(stderr.contains("--features wgpu"), "{stderr}");
    let out = bin()
        .args([
            "train", "stage1", "--source", &w, "--target", &w, "--steps", "1",
        ])
        .args(["--out", &dir.join("s1").display().to_string()])
        .env("INBETWEEN_DEVICE", "wgpu")
        .output()
        .unwrap();
    let stderr = failed(out);
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(stderr.contains("--features wgpu"), "{stderr}");
    assert!(!dir.join("s1").join("decoder.safetensors").exists());
}

/// Stage I gives back its own skeleton's motion: the bundled stage I on the bundled
/// character's own wave. The bound is a guard on the shipped model (13.95 cm mean when it was
/// bundled, docs/EXPERIMENTS.md "Stage I on its own skeleton"); the 3 cm target is not met yet.
#[test]
fn the_bundled_stage_one_rebuilds_its_own_character() {
    let dir = temp_dir("self-rebuild");
    let model = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/assets/models/941e93bffe241a02/stage1"
    );
    let out = dir.join("self.bvh").display().to_string();
    let out = run(&[
        "retarget",
        "--model",
        model,
        "default",
        "--compare",
        "default",
        "-o",
        &out,
    ]);
    let report = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mean: f32 = report
        .lines()
        .find_map(|l| l.trim().strip_prefix("decoder: mean "))
        .and_then(|l| l.split_once(" cm"))
        .and_then(|(cm, _)| cm.parse().ok())
        .unwrap_or_else(|| panic!("no decoder line: {report}"));
    assert!(mean < 16.0, "mean {mean} cm: {report}");
    let _ = std::fs::remove_dir_all(&dir);
}
