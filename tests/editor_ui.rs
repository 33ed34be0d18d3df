//! The editor driven through its real UI with egui_kittest (AccessKit labels, pointer and key
//! events), plus a snapshot of the main window rendered with wgpu (lavapipe in CI:
//! `WGPU_BACKEND=vulkan`). `UPDATE_SNAPSHOTS=1 cargo test --test editor_ui` rewrites it.

use inbetween_core::interp::FillMethod;
use std::time::Duration;

use egui::{Key, Modifiers, Vec2};
use egui_kittest::{Harness, kittest::Queryable};
use inbetween_editor::{EditorApp, ScriptedDialogs};

use eframe::egui;

#[path = "../crates/inbetween-io/tests/gltf_common/mod.rs"]
mod gltf_common;

const FILL_TIMEOUT: Duration = Duration::from_secs(20);

/// Snapshot options for pictures of the bundled demo filled by PC-MRL: the model's in-between
/// pose moves by a pixel or two at the hands and feet with how the tests share the CPU's threads
/// (the same build gives one image run alone and another beside the other tests; 111 and 564
/// pixels apart), so that many pixels may differ; a wrong pose or a changed layout differs by
/// thousands.
fn pcmrl_demo_snapshot() -> egui_kittest::SnapshotOptions {
    egui_kittest::SnapshotOptions::new().max_failed_pixels(800)
}

fn harness_with(dialogs: ScriptedDialogs) -> Harness<'static, EditorApp> {
    let mut h = Harness::builder()
        .with_size(Vec2::new(1280.0, 800.0))
        .build_eframe(move |cc| quiet(EditorApp::new(cc, Box::new(dialogs))));
    settle(&mut h);
    h
}

/// No autosave or recent files in the user's folder, and no recovery offer from it: tests own
/// their files.
fn quiet(mut app: EditorApp) -> EditorApp {
    app.recovery = None;
    app.offer_recovery = None;
    app.recent = inbetween_editor::recent::RecentFiles::default();
    app.body_map_store =
        Some(std::env::temp_dir().join(format!("inbetween-test-store-{}", std::process::id())));
    app
}

fn harness() -> Harness<'static, EditorApp> {
    harness_with(ScriptedDialogs::default())
}

/// Waits for the fill worker, then lets the UI catch up.
fn settle(h: &mut Harness<'static, EditorApp>) {
    assert!(
        h.state_mut().wait_for_fill(FILL_TIMEOUT),
        "the fill finishes"
    );
    h.run_steps(3);
}

/// The fill time is measured, so it differs from run to run: the pictures show the same fill
/// again, said to have taken half a millisecond.
fn show_a_fixed_fill_time(h: &mut Harness<'static, EditorApp>) {
    let fill = h.state().doc().fill().clone();
    let result = inbetween_editor::fill::FillResult {
        revision: fill.revision,
        method: fill.method.expect("filled"),
        secs: 0.0005,
        outcome: Ok((fill.clip.expect("a clip"), fill.global.expect("its FK"))),
        lerp: fill.lerp_global,
        contacts: fill.contacts.to_vec(),
        floor: fill.floor,
    };
    h.state_mut().accept_fill(result);
}

fn key_frames(h: &Harness<'static, EditorApp>) -> Vec<usize> {
    h.state().doc().keys().key_frames()
}

#[test]
fn add_a_key_at_the_playhead_then_undo_and_redo() {
    let mut h = harness();
    let before = key_frames(&h);
    for _ in 0..3 {
        h.key_press(Key::ArrowRight);
        h.run_steps(1);
    }
    assert_eq!(h.state().view().playhead(), 3, "arrows step the playhead");
    let revision = h.state().doc().revision();
    h.get_by_label("Add key").click();
    h.run_steps(2);
    assert!(key_frames(&h).contains(&3), "a key at the playhead");
    assert!(
        h.state().doc().revision() > revision,
        "a key change asks for a new fill"
    );
    settle(&mut h);
    assert!(!h.state().doc().fill_is_stale());
    h.get_by_label("Key at frame 3");

    h.get_by_label("Undo").click();
    h.run_steps(2);
    assert_eq!(key_frames(&h), before, "undo removes the key");
    h.key_press_modifiers(Modifiers::COMMAND | Modifiers::SHIFT, Key::Z);
    h.run_steps(2);
    assert!(key_frames(&h).contains(&3), "Ctrl+Shift+Z redoes");
    h.key_press_modifiers(Modifiers::COMMAND, Key::Z);
    h.run_steps(2);
    assert_eq!(key_frames(&h), before, "Ctrl+Z undoes");
}

#[test]
fn k_keys_and_delete_removes_the_selected_key() {
    let mut h = harness();
    let before = key_frames(&h);
    h.key_press(Key::ArrowRight);
    h.run_steps(1);
    h.key_press(Key::K);
    h.run_steps(2);
    assert!(key_frames(&h).contains(&1));
    assert_eq!(h.state().doc().selected_key(), Some(1));
    h.key_press(Key::Delete);
    h.run_steps(2);
    assert_eq!(key_frames(&h), before);
}

#[test]
fn drag_a_key_to_another_frame_is_one_undo_step() {
    let mut h = harness();
    let before = key_frames(&h);
    let from = before[1];
    let start = h
        .get_by_label(&format!("Key at frame {from}"))
        .rect()
        .center();
    let next = h
        .get_by_label(&format!("Key at frame {}", before[2]))
        .rect()
        .center();
    let px_per_frame = (next.x - start.x) / (before[2] - from) as f32;
    h.drag_at(start);
    h.run_steps(1);
    // Move in small steps, as a hand would: the key follows frame by frame.
    for i in 1..=4 {
        let x = start.x + px_per_frame * i as f32;
        h.hover_at(egui::pos2(x, start.y));
        h.run_steps(1);
    }
    let end = egui::pos2(start.x + px_per_frame * 4.0, start.y);
    h.drop_at(end);
    h.run_steps(2);
    let moved = key_frames(&h);
    assert!(!moved.contains(&from), "{moved:?}");
    assert!(moved.contains(&(from + 4)), "{moved:?}");
    assert_eq!(h.state().doc().selected_key(), Some(from + 4));
    h.get_by_label("Undo").click();
    h.run_steps(2);
    assert_eq!(key_frames(&h), before, "one undo reverts the whole drag");
}

#[test]
fn switching_the_interpolator_refills() {
    let mut h = harness();
    // PC-MRL when a model for the character is bundled or trained, else cubic.
    let default = if h.state().doc().model().model().is_some() {
        FillMethod::Pcmrl
    } else {
        FillMethod::Cubic
    };
    assert_eq!(h.state().doc().interpolator(), default);
    h.get_by_role_and_label(egui::accesskit::Role::ComboBox, "Fill")
        .click();
    h.run_steps(2);
    h.get_by_label("LERP").click();
    h.run_steps(2);
    assert_eq!(h.state().doc().interpolator(), FillMethod::Lerp);
    settle(&mut h);
    assert_eq!(h.state().doc().fill().method, Some(FillMethod::Lerp));
}

/// The confidence in the status bar, and when the floor gives every learned interval to cubic,
/// that the fill is then cubic throughout.
#[test]
fn the_status_says_how_sure_the_learned_fill_is() {
    let mut h = harness();
    if h.state().doc().model().model().is_none() {
        eprintln!("skipped: no model is bundled for the demo character");
        return;
    }
    settle(&mut h);
    let floor = h
        .state()
        .doc()
        .fill()
        .floor
        .expect("the bundled model has a floor");
    let percent = format!("confidence {:.0} %", 100.0 * floor.confidence);
    assert!(h.query_by_label_contains(&percent).is_some(), "{floor:?}");
    assert_eq!(
        h.query_by_label_contains("cubic throughout").is_some(),
        floor.confidence < 0.005,
        "{floor:?}"
    );
    // The confidence says the model filled: no "model ready" beside it to push the line past
    // the window's width.
    assert!(h.query_by_label("model ready").is_none());
}

#[test]
fn a_file_that_cannot_be_opened_shows_a_message_and_keeps_the_document() {
    let dialogs = ScriptedDialogs {
        open: vec!["/nonexistent/broken.txt".into()],
        ..ScriptedDialogs::default()
    };
    let mut h = harness_with(dialogs);
    let keys = key_frames(&h);
    h.get_by_label("File").click();
    h.run_steps(2);
    h.get_by_label_contains("Open…").click();
    h.run_steps(2);
    let msg = h.state().doc().message().cloned().expect("a message");
    assert!(
        msg.is_error && msg.text.contains("could not open"),
        "{msg:?}"
    );
    assert_eq!(key_frames(&h), keys, "the open document survives");
    h.get_by_label("Dismiss").click();
    h.run_steps(2);
    assert!(
        h.state().doc().message().is_none(),
        "{:?}",
        h.state().doc().message()
    );
}

#[test]
fn export_bvh_then_import_it_back() {
    let dir = std::env::temp_dir().join(format!("inbetween_editor_export_{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let out = dir.join("wave.bvh");
    let project = dir.join("wave.inbetween.json");
    let dialogs = ScriptedDialogs {
        open: vec![out.clone()],
        save: vec![project.clone(), out.clone()],
        ..ScriptedDialogs::default()
    };
    let mut h = harness_with(dialogs);
    let joints = h.state().doc().skeleton().len();
    let frames = h.state().doc().frames();
    h.get_by_label("File").click();
    h.run_steps(2);
    h.get_by_label("Export").click();
    h.run_steps(2);
    h.get_by_label("BVH…").click();
    h.run_steps(2);
    assert!(
        h.state_mut().wait_for_export(FILL_TIMEOUT),
        "the export finishes"
    );
    h.run_steps(1);
    let msg = h.state().doc().message().cloned().expect("a message");
    assert!(!msg.is_error, "{msg:?}");
    assert!(out.exists());
    // Re-import through File > Open.
    h.get_by_label("File").click();
    h.run_steps(2);
    h.get_by_label_contains("Open…").click();
    h.run_steps(2);
    // The import panel shows what was detected; keys every 5 frames instead of 10.
    assert!(h.state().import.is_some(), "the import panel is open");
    h.get_by_label_contains("Standing height");
    h.get_by_role_and_label(egui::accesskit::Role::SpinButton, "Key every")
        .set_value_accesskit(5.0);
    h.run_steps(2);
    assert_eq!(
        h.state().import.as_ref().map(|p| p.choice.key_every),
        Some(5)
    );
    h.get_by_role_and_label(egui::accesskit::Role::Button, "Import")
        .click_accesskit();
    h.run_steps(2);
    settle(&mut h);
    assert!(h.state().import.is_none());
    let doc = h.state().doc();
    assert_eq!(
        doc.keys().key_frames()[..3],
        [0, 5, 10],
        "keyed every 5 frames"
    );
    assert!(
        doc.message().is_none_or(|m| !m.is_error),
        "{:?}",
        doc.message()
    );
    assert_eq!(doc.skeleton().len(), joints);
    assert_eq!(doc.frames(), frames);
    // The imported motion is the ground truth: a ghost, and a per-frame error of the fill.
    assert!(doc.ground_truth().is_some());
    let errors = doc.fill().frame_errors_m.clone().unwrap_or_else(|| {
        panic!(
            "errors against the ground truth: {:?} {:?} stale {}",
            doc.fill().method,
            doc.fill().error,
            doc.fill_is_stale()
        )
    });
    assert_eq!(errors.len(), frames);
    assert!(errors.iter().all(|e| e.is_finite() && *e >= 0.0));
    h.run_steps(2);
    h.get_by_label_contains("Error against the ground truth");
    // Saved as a project and opened again, it keeps its ground truth (read again from the BVH
    // as it was imported).
    h.key_press_modifiers(Modifiers::COMMAND, Key::S);
    h.run_steps(2);
    assert!(project.exists(), "{:?}", h.state().doc().message());
    h.state_mut().open_project(&project);
    settle(&mut h);
    let doc = h.state().doc();
    assert!(
        doc.message().is_none_or(|m| !m.is_error),
        "{:?}",
        doc.message()
    );
    assert!(
        doc.ground_truth().is_some(),
        "the reopened project's ground truth"
    );
    assert_eq!(
        doc.fill().frame_errors_m.as_ref().map(|e| e.len()),
        Some(frames)
    );
    // Without its source, the project still opens and says what it lacks.
    std::fs::remove_file(&out).expect("remove the source");
    h.state_mut().open_project(&project);
    h.run_steps(2);
    let doc = h.state().doc();
    assert!(doc.ground_truth().is_none());
    let message = doc.message().map(|m| m.text.clone()).unwrap_or_default();
    assert!(message.contains("its ground truth"), "{message}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn main_window_snapshot() {
    let mut h = Harness::builder()
        .with_size(Vec2::new(1280.0, 800.0))
        .wgpu()
        .build_eframe(|cc| quiet(EditorApp::new(cc, Box::new(ScriptedDialogs::default()))));
    settle(&mut h);
    // Select a joint and put the playhead mid-wave so the picture shows both.
    h.state_mut()
        .apply(inbetween_editor::ViewCommand::SetPlayhead(21));
    let hand = h.state().doc().skeleton().find("RightHand");
    h.state_mut()
        .apply(inbetween_editor::ViewCommand::SelectJoint(hand));
    h.run_steps(3);
    // The fill time is measured, so it differs from run to run: show a fixed one in the picture.
    show_a_fixed_fill_time(&mut h);
    h.run_steps(1);
    h.snapshot_options("editor_main_window", &pcmrl_demo_snapshot());
}

#[test]
fn adapt_to_this_character_trains_a_model_that_then_fills() {
    // The demo exported as BVH is the source motion; tiny presets and a few steps keep it short.
    let dir = std::env::temp_dir().join(format!("inbetween_editor_adapt_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let src = dir.join("source");
    std::fs::create_dir_all(&src).expect("temp dir");
    let dialogs = ScriptedDialogs {
        save: vec![src.join("wave.bvh")],
        folders: vec![src.clone()],
        ..ScriptedDialogs::default()
    };
    let mut h = harness_with(dialogs);
    h.get_by_label("File").click();
    h.run_steps(2);
    h.get_by_label("Export").click();
    h.run_steps(2);
    h.get_by_label("BVH…").click();
    h.run_steps(2);
    assert!(
        h.state_mut().wait_for_export(FILL_TIMEOUT),
        "the export finishes"
    );
    h.run_steps(1);
    assert!(src.join("wave.bvh").exists());

    {
        let adapt = &mut h.state_mut().adapt;
        adapt.exe = Some(env!("CARGO_BIN_EXE_inbetween").into());
        adapt.store = Some(dir.join("store"));
        // A residual stage II: one model on the blend base, as the default recipe.
        adapt.presets = ["tiny".into(), "tiny-delta".into()];
        adapt.steps = [4, 4];
    }
    h.get_by_label("Model").click();
    h.run_steps(2);
    h.get_by_label("Adapt to this character…").click();
    h.run_steps(2);
    h.get_by_label("Choose folder…").click();
    h.run_steps(2);
    assert_eq!(h.state().adapt.source.as_deref(), Some(src.as_path()));
    let start = h.get_by_label("Start");
    start.click_accesskit();
    h.run_steps(2);
    assert!(h.state().adapt.running(), "{:?}", h.state().adapt.status);
    let deadline = std::time::Instant::now() + Duration::from_secs(240);
    while h.state().adapt.running() && std::time::Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(100));
        h.run_steps(1);
    }
    let status = h.state().adapt.status.clone().unwrap_or_default();
    assert!(status.starts_with("done"), "{status}");
    // The new model is loaded on the fill worker, then fills.
    settle(&mut h);
    assert!(
        h.state().doc().model().model().is_some(),
        "{:?}",
        h.state().doc().model()
    );
    let model = h.state().doc().model().model().cloned();
    let model = model.expect("a model");
    assert!(model.members().is_empty(), "one model");
    assert!(
        model.config().preset.starts_with("tiny-delta+blend"),
        "{}",
        model.config().preset
    );
    assert_eq!(h.state().doc().interpolator(), FillMethod::Pcmrl);
    settle(&mut h);
    let fill = &h.state().doc().fill();
    assert_eq!(fill.method, Some(FillMethod::Pcmrl));
    assert!(fill.error.is_none(), "{:?}", fill.error);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn adapt_offers_the_recipes_budgets_and_their_time() {
    use inbetween_learn::recipe::Budget;
    let mut h = harness();
    h.get_by_label("Model").click();
    h.run_steps(2);
    h.get_by_label("Adapt to this character…").click();
    h.run_steps(2);
    assert_eq!(h.state().adapt.steps, Budget::Standard.steps());
    h.get_by_label("Budget").click();
    h.run_steps(2);
    h.get_by_label("Quick (to try a character)").click();
    h.run_steps(2);
    assert_eq!(h.state().adapt.steps, Budget::Quick.steps());
    // The estimate follows the steps, and other steps are a custom budget.
    let estimate = |steps| {
        format!(
            "about {} on a 2-core CPU",
            inbetween_editor::adapt::fmt_duration(inbetween_editor::adapt::estimated_secs(steps))
        )
    };
    h.get_by_label_contains(&estimate(Budget::Quick.steps()));
    h.state_mut().adapt.steps = [700, 90];
    h.run_steps(2);
    assert_eq!(h.get_by_label("Budget").value().as_deref(), Some("custom"));
    h.get_by_label_contains(&estimate([700, 90]));
    assert!(estimate([700, 90]) != estimate(Budget::Quick.steps()));
}

/// The picture of "Adapt to this character" in `screenshots/`, rendered by the real app with wgpu
/// while a real `cpu` run trains on CMU clips (about a minute). Not part of `cargo test`:
/// `UPDATE_SNAPSHOTS=1 cargo test --release --test editor_ui adapt_screenshot -- --ignored`.
#[test]
#[ignore = "trains for a minute and needs the shared data; writes screenshots/adapt_progress.png"]
fn adapt_screenshot() {
    let data = std::env::var("INBETWEEN_DATA").unwrap_or_else(|_| "../shared/data".into());
    let source = std::path::PathBuf::from(data).join("cmu_mb");
    let store = std::env::temp_dir().join(format!("inbetween_adapt_shot_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&store);
    let mut h = Harness::builder()
        .with_size(Vec2::new(1280.0, 800.0))
        .wgpu()
        .build_eframe(move |cc| {
            quiet(EditorApp::new(
                cc,
                Box::new(ScriptedDialogs {
                    folders: vec![source],
                    ..ScriptedDialogs::default()
                }),
            ))
        });
    settle(&mut h);
    {
        let adapt = &mut h.state_mut().adapt;
        adapt.exe = Some(env!("CARGO_BIN_EXE_inbetween").into());
        adapt.store = Some(store.clone());
        adapt.steps = inbetween_learn::recipe::Budget::Quick.steps();
    }
    h.get_by_label("Model").click();
    h.run_steps(2);
    h.get_by_label("Adapt to this character…").click();
    h.run_steps(2);
    h.get_by_label("Choose folder…").click();
    h.run_steps(2);
    h.get_by_label("Start").click_accesskit();
    let until = std::time::Instant::now() + Duration::from_secs(75);
    while std::time::Instant::now() < until {
        std::thread::sleep(Duration::from_millis(500));
        h.run_steps(1);
    }
    h.run_steps(3);
    h.snapshot_options(
        "adapt_progress",
        &egui_kittest::SnapshotOptions::new().output_path("screenshots"),
    );
    h.get_by_label("Cancel").click_accesskit();
    h.run_steps(2);
    let deadline = std::time::Instant::now() + Duration::from_secs(60);
    while h.state().adapt.running() && std::time::Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(100));
        h.run_steps(1);
    }
    let _ = std::fs::remove_dir_all(&store);
}

#[test]
fn point_cloud_shows_its_distance_histogram_and_sigma_changes_it() {
    // Tall enough that the whole inspector shows without scrolling.
    let mut h = Harness::builder()
        .with_size(Vec2::new(1280.0, 1100.0))
        .build_eframe(|cc| quiet(EditorApp::new(cc, Box::new(ScriptedDialogs::default()))));
    settle(&mut h);
    h.get_by_label("Show point cloud").click();
    h.run_steps(3);
    assert!(h.state().view().point_cloud().visible);
    let before = h.state().view().point_cloud().sigma_m;
    assert!(
        h.query_by_label_contains("Distance to bone: mean")
            .is_some()
    );
    h.get_by_role_and_label(egui::accesskit::Role::Slider, "σ")
        .focus();
    h.run_steps(1);
    for _ in 0..5 {
        h.key_press(Key::ArrowRight);
        h.run_steps(1);
    }
    let after = h.state().view().point_cloud().sigma_m;
    assert!(after > before, "σ {before} → {after}");
    h.run_steps(3);
    let label = format!("(σ = {:.1} cm)", after * 100.0);
    assert!(
        h.query_by_label_contains(&label).is_some(),
        "the histogram follows σ: {label}"
    );
    // Colour by joint instead of body group.
    h.get_by_label("joint").click();
    h.run_steps(2);
    assert!(h.state().view().point_cloud().by_joint);
}

#[test]
fn copy_a_key_and_paste_it_at_the_playhead() {
    let mut h = harness();
    let first = key_frames(&h)[1];
    h.get_by_label(&format!("Key at frame {first}")).click();
    h.run_steps(2);
    assert_eq!(h.state().doc().selected_key(), Some(first));
    h.key_press_modifiers(Modifiers::COMMAND, Key::C);
    h.run_steps(1);
    for _ in 0..3 {
        h.key_press(Key::ArrowRight);
        h.run_steps(1);
    }
    let at = h.state().view().playhead();
    assert!(!key_frames(&h).contains(&at));
    h.key_press_modifiers(Modifiers::COMMAND, Key::V);
    h.run_steps(2);
    let doc = h.state().doc();
    assert!(doc.keys().contains(at), "pasted at the playhead {at}");
    assert_eq!(doc.keys().get(at), doc.keys().get(first), "the same pose");
    h.key_press_modifiers(Modifiers::COMMAND, Key::Z);
    h.run_steps(2);
    assert!(!key_frames(&h).contains(&at), "one undo removes the paste");
}

#[test]
fn ctrl_v_pastes_copied_keys_as_a_key_whatever_the_system_clipboard_holds() {
    // The window hands Ctrl+C and Ctrl+V to the editor as keys, not as the system clipboard's
    // copy and paste events (which carry nothing while that clipboard holds no text).
    assert!(!inbetween_editor::native_options().clipboard_shortcuts);
    let mut h = harness();
    let keys = key_frames(&h);
    select_summary_key(&mut h, keys[1]);
    h.key_press_modifiers(Modifiers::COMMAND, Key::C);
    h.run_steps(1);
    let at = keys[1] + 3;
    assert!(!keys.contains(&at));
    h.state_mut()
        .apply(inbetween_editor::ViewCommand::SetPlayhead(at));
    h.run_steps(1);
    h.key_press_modifiers(Modifiers::COMMAND, Key::V);
    h.run_steps(2);
    assert!(
        key_frames(&h).contains(&at),
        "the copied key pasted at {at}"
    );
    // While a text field has the keyboard, Ctrl+V is the field's, not a paste of keys.
    let before = key_frames(&h);
    h.state_mut()
        .apply(inbetween_editor::ViewCommand::SetPlayhead(at + 2));
    h.get_by_role_and_label(egui::accesskit::Role::SpinButton, "Retime ×")
        .focus();
    h.run_steps(2);
    assert!(
        h.ctx.egui_wants_keyboard_input(),
        "the field has the keyboard"
    );
    h.key_press_modifiers(Modifiers::COMMAND, Key::V);
    h.run_steps(2);
    assert_eq!(key_frames(&h), before, "no keys pasted into a text field");
}

/// Onion skin and the ground-truth ghost start off (they lie over the character in the front
/// and side views) and the View menu turns them on.
#[test]
fn onion_skin_and_the_ghost_start_off_and_the_view_menu_turns_them_on() {
    let mut h = harness();
    assert!(!h.state().view().onion_skin());
    assert!(!h.state().view().show_ground_truth());
    h.get_by_label("View").click();
    h.run_steps(2);
    h.get_by_label("Onion skin (previous and next key)").click();
    h.run_steps(2);
    assert!(h.state().view().onion_skin());
}

/// Follow centres the character at once (it may be at the view's edge), then moves with it.
#[test]
fn follow_centres_the_character_when_turned_on() {
    let mut h = harness();
    let target = &mut h.state_mut().viewport.camera.target;
    *target += glam::Vec3::new(1.5, 0.0, -1.0);
    h.run_steps(2);
    h.get_by_label("Follow").click();
    h.run_steps(3);
    let app = h.state();
    assert!(app.viewport.follow);
    let root = app.doc().pose_at(app.view().playhead()).root_pos;
    let target = app.viewport.camera.target;
    assert!(
        (target.x - root.x).abs() < 1e-3 && (target.z - root.z).abs() < 1e-3,
        "the camera looks at the root: {target} vs {root}"
    );
}

#[test]
fn the_a_b_view_overlays_lerp_on_the_same_keys() {
    let mut h = harness();
    h.get_by_label("View").click();
    h.run_steps(2);
    h.get_by_label("Compare with LERP (A/B overlay)").click();
    h.run_steps(2);
    assert!(h.state().view().compare_lerp());
    let doc = h.state().doc();
    if doc.fill().method == Some(FillMethod::Lerp) {
        assert!(
            doc.fill().lerp_global.is_none(),
            "nothing to compare LERP with"
        );
    } else {
        let lerp = doc
            .fill()
            .lerp_global
            .clone()
            .expect("LERP of the same keys");
        assert_eq!(lerp.frames(), doc.frames());
    }
}

#[test]
fn save_a_project_open_it_again_and_recover_an_autosave() {
    let dir = std::env::temp_dir().join(format!("inbetween_editor_project_{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join("wave.inbetween.json");
    let dialogs = ScriptedDialogs {
        save: vec![path.clone()],
        open: vec![path.clone()],
        ..ScriptedDialogs::default()
    };
    let mut h = harness_with(dialogs);
    h.key_press(Key::ArrowRight);
    h.run_steps(1);
    h.key_press(Key::K);
    h.run_steps(2);
    let keys = key_frames(&h);
    assert!(keys.contains(&1));
    h.get_by_label("File").click();
    h.run_steps(2);
    h.get_by_label_contains("Save project as…").click();
    h.run_steps(2);
    assert!(path.exists(), "{:?}", h.state().doc().message());
    // Open it again through File ▸ Open (a project skips the import panel).
    h.get_by_label("Undo").click();
    h.run_steps(2);
    assert!(!key_frames(&h).contains(&1));
    h.get_by_label("File").click();
    h.run_steps(2);
    h.get_by_label_contains("Open…").click();
    h.run_steps(2);
    settle(&mut h);
    assert_eq!(key_frames(&h), keys, "the saved keys are back");
    // A recovery file found at start is offered back.
    h.state_mut().offer_recovery = Some(path.clone());
    h.get_by_label("Undo").click();
    h.run_steps(2);
    h.get_by_label("Recover").click_accesskit();
    h.run_steps(2);
    settle(&mut h);
    assert!(h.state().offer_recovery.is_none());
    assert_eq!(key_frames(&h), keys, "recovered");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_gltf_character_brings_its_mesh_and_the_view_switches_mesh_and_bones() {
    let dir = std::env::temp_dir().join(format!("inbetween_editor_mesh_{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join("rig.gltf");
    let (doc, _) = gltf_common::centimetre_rig();
    std::fs::write(&path, serde_json::to_vec(&doc).expect("json")).expect("write");
    let dialogs = ScriptedDialogs {
        open: vec![path],
        ..ScriptedDialogs::default()
    };
    let mut h = harness_with(dialogs);
    h.get_by_label("File").click();
    h.run_steps(2);
    h.get_by_label_contains("Open…").click();
    h.run_steps(2);
    h.get_by_role_and_label(egui::accesskit::Role::Button, "Import")
        .click_accesskit();
    h.run_steps(2);
    settle(&mut h);
    let mesh = h.state().doc().mesh().cloned().expect("the glTF's mesh");
    assert_eq!(mesh.triangle_count(), 1);
    assert_eq!(
        h.state().view().display(),
        inbetween_editor::CharacterDisplay::Both
    );
    h.get_by_label("View").click();
    h.run_steps(2);
    h.get_by_label("Bones").click();
    h.run_steps(2);
    assert_eq!(
        h.state().view().display(),
        inbetween_editor::CharacterDisplay::Bones
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn side_by_side_a_b_and_onion_skin_of_the_in_betweens_snapshot() {
    let mut h = Harness::builder()
        .with_size(Vec2::new(1280.0, 800.0))
        .wgpu()
        .build_eframe(|cc| quiet(EditorApp::new(cc, Box::new(ScriptedDialogs::default()))));
    settle(&mut h);
    h.get_by_label("View").click();
    h.run_steps(2);
    h.get_by_label("A/B side by side").click();
    h.run_steps(2);
    h.get_by_label("Fill | LERP").click();
    h.run_steps(2);
    assert_eq!(
        h.state().view().side_by_side(),
        Some(inbetween_editor::CompareWith::Lerp)
    );
    h.state_mut()
        .apply(inbetween_editor::ViewCommand::SetOnionSkin(true));
    h.state_mut()
        .apply(inbetween_editor::ViewCommand::SetOnionEvery(3));
    h.state_mut()
        .apply(inbetween_editor::ViewCommand::SetPlayhead(21));
    settle(&mut h);
    show_a_fixed_fill_time(&mut h);
    h.run_steps(2);
    h.snapshot_options("editor_side_by_side", &pcmrl_demo_snapshot());
    // Ground truth is refused with a message when the document has none.
    h.state_mut()
        .apply(inbetween_editor::ViewCommand::SetSideBySide(Some(
            inbetween_editor::CompareWith::GroundTruth,
        )));
    assert_eq!(
        h.state().view().side_by_side(),
        Some(inbetween_editor::CompareWith::Lerp)
    );
    assert!(h.state().doc().message().is_some_and(|m| m.is_error));
}

#[test]
fn turn_a_joint_with_the_rotate_gizmo_and_type_its_angle() {
    let mut h = harness();
    h.state_mut()
        .apply(inbetween_editor::ViewCommand::SetPlayhead(5));
    let joint = h
        .state()
        .doc()
        .skeleton()
        .find("LeftForeArm")
        .expect("joint");
    h.state_mut()
        .apply(inbetween_editor::ViewCommand::SelectJoint(Some(joint)));
    settle(&mut h);
    assert!(!h.state().doc().keys().contains(5));
    let before = key_frames(&h);
    // A point on the ring about world Y: the joint plus the ring radius along X.
    let rect = h.get_by_label("3D viewport").rect();
    let camera = h.state().viewport.camera;
    let centre =
        inbetween_editor::document::FramePose::at(h.state().doc(), h.state().view().playhead()).pos
            [joint];
    let r = inbetween_editor::gizmo::ring_radius_m(&camera, rect, centre, 1);
    let project = |p: glam::Vec3| camera.project(rect, p).expect("on screen");
    let c = project(centre);
    let start = project(centre + glam::Vec3::X * r);
    h.drag_at(start);
    h.run_steps(1);
    // A quarter of a circle around the joint on screen, in small steps.
    let v = start - c;
    for i in 1..=6 {
        let a = std::f32::consts::FRAC_PI_2 * i as f32 / 6.0;
        let p = c + egui::vec2(
            v.x * a.cos() + v.y * a.sin(),
            -v.x * a.sin() + v.y * a.cos(),
        );
        h.hover_at(p);
        h.run_steps(1);
    }
    h.drop_at(c + egui::vec2(v.y, -v.x));
    h.run_steps(2);
    assert_eq!(
        h.state().viewport.camera.yaw_rad,
        camera.yaw_rad,
        "the camera did not orbit"
    );
    let doc = h.state().doc();
    let key = doc.keys().get(5).expect("the drag keyed the playhead");
    let old = doc.pose_at(4).rot_local[joint];
    assert!(
        key.rot_local[joint].angle_between(old) > 0.5,
        "the joint turned"
    );
    h.get_by_label("Undo").click();
    h.run_steps(2);
    assert_eq!(key_frames(&h), before, "one undo reverts the whole drag");

    // Numeric editing: type an angle into the inspector.
    h.get_by_role_and_label(egui::accesskit::Role::SpinButton, "rot z")
        .set_value_accesskit(45.0);
    h.run_steps(2);
    let key = h
        .state()
        .doc()
        .keys()
        .get(5)
        .cloned()
        .expect("typed values key the pose");
    let (z, _, _) = key.rot_local[joint].to_euler(glam::EulerRot::ZYX);
    assert!(
        (z.to_degrees() - 45.0).abs() < 0.01,
        "z = {}",
        z.to_degrees()
    );

    // Typing the value shown back in, where there is no key, makes no key (once the fill
    // of the new key is in: the field shows the fill).
    h.key_press(Key::ArrowRight);
    h.run_steps(2);
    settle(&mut h);
    let frame = h.state().view().playhead();
    assert!(!h.state().doc().keys().contains(frame));
    let shown = h.state().doc().pose_at(frame).rot_local[joint]
        .to_euler(glam::EulerRot::ZYX)
        .0
        .to_degrees();
    h.get_by_role_and_label(egui::accesskit::Role::SpinButton, "rot z")
        .set_value_accesskit(f64::from((shown * 1000.0).round() / 1000.0));
    h.run_steps(2);
    assert!(
        !h.state().doc().keys().contains(frame),
        "an unchanged value is no edit"
    );
}

#[test]
fn the_viewport_toolbar_switches_views_and_ring_axes() {
    use inbetween_editor::camera::{Projection, ViewPreset};
    use inbetween_editor::gizmo::GizmoSpace;
    let mut h = harness();
    assert_eq!(h.state().viewport.gizmo_space, GizmoSpace::World);
    h.get_by_label("Local").click();
    h.run_steps(2);
    assert_eq!(h.state().viewport.gizmo_space, GizmoSpace::Local);
    h.get_by_label("Parent").click();
    h.run_steps(2);
    assert_eq!(h.state().viewport.gizmo_space, GizmoSpace::Parent);
    h.get_by_label("Side").click();
    h.run_steps(2);
    let camera = h.state().viewport.camera;
    assert_eq!(camera.preset, ViewPreset::Side);
    assert_eq!(camera.projection, Projection::Orthographic);
    // Keys: 7 top, 5 back to perspective.
    h.key_press(Key::Num7);
    h.run_steps(2);
    assert_eq!(h.state().viewport.camera.preset, ViewPreset::Top);
    h.key_press(Key::Num5);
    h.run_steps(2);
    assert_eq!(
        h.state().viewport.camera.projection,
        Projection::Perspective
    );
}

/// The outliner's row of a joint: the leftmost of that name (the inspector on the right shows
/// the selected joint's name too).
fn outliner_row<'a>(h: &'a Harness<'static, EditorApp>, name: &'a str) -> egui_kittest::Node<'a> {
    h.get_all_by_label(name)
        .min_by(|a, b| a.rect().left().total_cmp(&b.rect().left()))
        .expect("an outliner row")
}

#[test]
fn pick_a_joint_in_the_outliner_by_searching_for_it() {
    let mut h = harness();
    let hand = h.state().doc().skeleton().find("LeftHand").expect("joint");
    h.get_by_label("Find").click();
    h.run_steps(1);
    h.get_by_label("Find").type_text("lefthand");
    h.run_steps(2);
    outliner_row(&h, "LeftHand").click();
    h.run_steps(2);
    assert_eq!(h.state().view().selected_joint(), Some(hand));
    // The viewport's selection shows in the outliner: clicking the row again clears it.
    outliner_row(&h, "LeftHand").click();
    h.run_steps(2);
    assert_eq!(h.state().view().selected_joint(), None);
}

#[test]
fn mirror_a_pose_from_the_edit_menu() {
    let mut h = harness();
    let doc = h.state().doc();
    let frame = key_frames(&h)[1];
    let l = doc.skeleton().find("LeftForeArm").expect("joint");
    h.state_mut()
        .apply(inbetween_editor::ViewCommand::SetPlayhead(frame));
    h.run_steps(2);
    let before = h.state().doc().keys().get(frame).cloned().expect("a key");
    h.get_by_label("Edit").click();
    h.run_steps(2);
    h.get_by_label("Mirror pose").hover();
    h.run_steps(2);
    h.get_all_by_label("Flip pose")
        .next()
        .expect("whole-pose flip")
        .click();
    h.run_steps(2);
    let after = h
        .state()
        .doc()
        .keys()
        .get(frame)
        .cloned()
        .expect("still a key");
    assert_ne!(after.rot_local[l], before.rot_local[l], "the pose changed");
    let flipped_back = {
        h.get_by_label("Edit").click();
        h.run_steps(2);
        h.get_by_label("Mirror pose").hover();
        h.run_steps(2);
        h.get_all_by_label("Flip pose")
            .next()
            .expect("flip")
            .click();
        h.run_steps(2);
        h.state().doc().keys().get(frame).cloned().expect("a key")
    };
    for j in 0..before.rot_local.len() {
        assert!(
            flipped_back.rot_local[j].angle_between(before.rot_local[j]) < 1e-3,
            "flipping twice gives the pose back"
        );
    }
    h.get_by_label("Undo").click();
    h.run_steps(2);
    h.get_by_label("Undo").click();
    h.run_steps(2);
    assert_eq!(
        h.state().doc().keys().get(frame),
        Some(&before),
        "two undos"
    );
}

#[test]
fn save_starts_in_the_newest_projects_folder_never_in_the_source_motions() {
    let dir = std::env::temp_dir().join(format!("inbetween_save_folder_{}", std::process::id()));
    let (data, work) = (dir.join("data"), dir.join("work"));
    for d in [&data, &work] {
        std::fs::create_dir_all(d).expect("temp dir");
    }
    for f in [data.join("walk.bvh"), work.join("walk.inbetween.json")] {
        std::fs::write(&f, "").expect("file");
    }
    let mut h = harness_with(ScriptedDialogs {
        native: false,
        ..ScriptedDialogs::default()
    });
    let save_dialog_folder = |h: &mut Harness<'static, EditorApp>| {
        h.get_by_label("File").click();
        h.run_steps(2);
        h.get_by_label_contains("Save project as…").click();
        h.run_steps(2);
        let folder = h
            .state_mut()
            .in_app_dialog_mut()
            .expect("the in-app dialog is open")
            .folder()
            .to_path_buf();
        h.get_by_label("Cancel").click();
        h.run_steps(2);
        folder
    };
    // A motion read from a data folder: the save starts in the working folder.
    h.state_mut().recent.push(&data.join("walk.bvh"));
    let folder = save_dialog_folder(&mut h);
    assert_ne!(folder, data);
    assert_eq!(folder, std::env::current_dir().expect("cwd"));
    // Once a project was saved or opened, in that project's folder.
    h.state_mut().recent.push(&work.join("walk.inbetween.json"));
    h.state_mut().recent.push(&data.join("walk.bvh"));
    assert_eq!(save_dialog_folder(&mut h), work);
    let _ = std::fs::remove_dir_all(&dir);
}

/// A desktop without a native file dialog (no xdg-desktop-portal): the in-app dialog asks, the
/// project and the export are written, and both read back.
#[test]
fn without_a_native_dialog_the_in_app_one_saves_a_project_and_exports_a_bvh() {
    let dir = std::env::temp_dir().join(format!("inbetween_editor_in_app_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    let mut h = harness_with(ScriptedDialogs {
        native: false,
        ..ScriptedDialogs::default()
    });
    assert!(!h.state().has_unsaved_changes(), "a new document is saved");
    h.key_press(Key::ArrowRight);
    h.run_steps(1);
    h.key_press(Key::K);
    h.run_steps(2);
    assert!(h.state().has_unsaved_changes());
    let keys = key_frames(&h);

    h.get_by_label("File").click();
    h.run_steps(2);
    h.get_by_label_contains("Save project as…").click();
    h.run_steps(2);
    h.state_mut()
        .in_app_dialog_mut()
        .expect("the in-app dialog is open")
        .set_folder(&dir);
    h.run_steps(2);
    h.get_by_label("Save").click();
    h.run_steps(2);
    let project = dir.join("Inbetween_humanoid.inbetween.json");
    assert!(project.exists(), "{:?}", h.state().doc().message());
    assert!(!h.state().has_unsaved_changes());
    assert_eq!(h.state().project_path.as_deref(), Some(project.as_path()));
    let back = inbetween_io::project::Project::read(&project).expect("the project reads back");
    assert_eq!(back.keys.key_frames(), keys);

    h.get_by_label("File").click();
    h.run_steps(2);
    h.get_by_label("Export").click();
    h.run_steps(2);
    h.get_by_label("BVH…").click();
    h.run_steps(2);
    h.state_mut()
        .in_app_dialog_mut()
        .expect("the in-app dialog is open")
        .set_folder(&dir);
    h.run_steps(2);
    h.get_by_label("Save").click();
    h.run_steps(2);
    assert!(
        h.state_mut().wait_for_export(FILL_TIMEOUT),
        "the export finishes"
    );
    let bvh = dir.join("Inbetween_humanoid.bvh");
    let motion = inbetween_io::load_motion(&bvh, &inbetween_io::LoadOptions::default())
        .expect("the export reads back");
    assert_eq!(motion.clips[0].clip.frames(), h.state().doc().frames());
    let _ = std::fs::remove_dir_all(&dir);
}

/// Quit with unsaved changes asks Save / Don't save / Cancel; Cancel keeps the window.
#[test]
fn quitting_with_unsaved_changes_asks_first() {
    let mut h = harness();
    h.key_press(Key::ArrowRight);
    h.run_steps(1);
    h.key_press(Key::K);
    h.run_steps(2);
    assert!(h.state().has_unsaved_changes());
    for (answer, closes) in [("Cancel", false), ("Don't save", true)] {
        h.get_by_label("File").click();
        h.run_steps(2);
        h.get_by_label("Quit").click();
        h.run_steps(2);
        h.get_by_label_contains("before closing?");
        h.get_by_label(answer).click();
        h.run_steps(2);
        assert_eq!(h.state().closing(), closes, "{answer}");
        assert!(h.query_by_label_contains("before closing?").is_none());
    }
}

/// The menu bar carries the title (no title bar without a window manager): the project's name
/// once saved, * while unsaved; File ▸ New asks first, then starts again on the bundled character.
#[test]
fn the_title_names_the_project_and_marks_unsaved_changes_and_file_new_starts_again() {
    let dir = std::env::temp_dir().join(format!("inbetween_title_{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let project = dir.join("walk.inbetween.json");
    let mut h = harness_with(ScriptedDialogs {
        save: vec![project.clone()],
        ..ScriptedDialogs::default()
    });
    let keys = key_frames(&h);
    let name = h.state().doc().name().to_string();
    assert!(h.query_by_label(&name).is_some(), "the title: {name}");
    h.key_press(Key::ArrowRight);
    h.run_steps(1);
    h.key_press(Key::K);
    h.run_steps(2);
    assert!(
        h.query_by_label(&format!("* {name}")).is_some(),
        "marked unsaved"
    );
    h.key_press_modifiers(Modifiers::COMMAND, Key::S);
    h.run_steps(2);
    assert!(project.exists());
    let title = h.state().document_title();
    assert!(title.starts_with("walk.inbetween.json"), "{title}");
    assert!(h.query_by_label(&title).is_some());
    h.key_press(Key::ArrowRight);
    h.run_steps(1);
    h.key_press(Key::K);
    h.run_steps(2);
    assert!(
        h.state()
            .document_title()
            .starts_with("* walk.inbetween.json")
    );
    // File ▸ New asks about the project's changes; Cancel keeps them, Don't save starts again.
    for (answer, new) in [("Cancel", false), ("Don't save", true)] {
        h.get_by_label("File").click();
        h.run_steps(2);
        h.get_by_label("New").click();
        h.run_steps(2);
        h.get_by_label_contains(
            "Save the changes to the project “walk.inbetween.json” before starting a new one?",
        );
        h.get_by_label(answer).click();
        h.run_steps(2);
        assert_eq!(h.state().project_path.is_none(), new, "{answer}");
    }
    settle(&mut h);
    assert_eq!(key_frames(&h), keys, "the bundled character's keys");
    assert!(!h.state().has_unsaved_changes());
    assert_eq!(h.state().document_title(), name);
    let _ = std::fs::remove_dir_all(&dir);
}

/// A message floats over the viewport: shown or gone, the viewport's toolbar stays where it is
/// (a click aimed at a button lands on it).
#[test]
fn a_message_moves_neither_the_viewport_nor_its_toolbar() {
    let mut h = harness();
    let front = h.get_by_label("Front").rect();
    let viewport = h.get_by_label("3D viewport").rect();
    h.state_mut()
        .apply(inbetween_editor::EditCommand::ShowMessage(
            inbetween_editor::Message {
                is_error: true,
                text: "07_05.bvh: resampled from 120 to 30 fps".into(),
            },
        ));
    h.run_steps(3);
    assert!(h.query_by_label("Dismiss").is_some(), "the message shows");
    assert_eq!(h.get_by_label("Front").rect(), front);
    assert_eq!(h.get_by_label("3D viewport").rect(), viewport);
    let dismiss = h.get_by_label("Dismiss").rect();
    assert!(viewport.contains_rect(dismiss), "over the viewport");
    assert!(dismiss.top() > front.bottom(), "below the toolbar");
    h.get_by_label("Dismiss").click();
    h.run_steps(2);
    assert!(h.state().doc().message().is_none());
}

#[test]
fn copy_and_paste_a_pose_through_the_edit_menu() {
    let mut h = harness();
    let first = key_frames(&h)[1];
    h.get_by_label(&format!("Key at frame {first}")).click();
    h.run_steps(2);
    h.get_by_label("Edit").click();
    h.run_steps(2);
    h.get_by_label_contains("Copy pose").click();
    h.run_steps(2);
    for _ in 0..3 {
        h.key_press(Key::ArrowRight);
        h.run_steps(1);
    }
    let at = h.state().view().playhead();
    assert!(!key_frames(&h).contains(&at));
    h.get_by_label("Edit").click();
    h.run_steps(2);
    h.get_by_label_contains("Paste pose").click();
    h.run_steps(2);
    let doc = h.state().doc();
    assert_eq!(
        doc.keys().get(at),
        doc.keys().get(first),
        "the copied pose, keyed at {at}"
    );
}

#[test]
fn drag_a_foot_by_its_ik_handle_over_the_ground() {
    let mut h = harness();
    h.state_mut()
        .apply(inbetween_editor::ViewCommand::SetPlayhead(5));
    settle(&mut h);
    let doc = h.state().doc();
    let anatomy = doc.anatomy().cloned().expect("a body");
    let (left, right) = (
        anatomy.end_effectors.left_ankle,
        anatomy.end_effectors.right_ankle,
    );
    let before = inbetween_editor::document::FramePose::at(doc, 5);
    assert!(before.pos[left].y < inbetween_editor::ik::ON_GROUND_M);
    let rect = h.get_by_label("3D viewport").rect();
    let camera = h.state().viewport.camera;
    let start = camera.project(rect, before.pos[left]).expect("on screen");
    let undo_keys = key_frames(&h);
    // Bend the knees first (the hips down, planted feet kept): a straight leg cannot slide.
    {
        use inbetween_editor::ik;
        let doc = h.state().doc();
        let handles = ik::handles(doc.skeleton(), &anatomy);
        let hips = handles.iter().find(|x| x.label == "hips").expect("hips");
        let key = doc.keys().get(5).cloned().unwrap_or_else(|| doc.pose_at(5));
        let keep = ik::planted_feet(doc.skeleton(), &handles, &key);
        let lowered = ik::solve(
            doc.skeleton(),
            hips,
            &key,
            before.pos[hips.joint] - glam::Vec3::Y * 0.08,
            None,
            &keep,
        );
        h.state_mut().apply(inbetween_editor::EditCommand::SetPose {
            label: "lower",
            frame: 5,
            pose: lowered,
        });
        h.run_steps(2);
    }
    let undo_keys_after_lowering = key_frames(&h);
    assert!(undo_keys_after_lowering.contains(&5));
    let before = inbetween_editor::document::FramePose::at(h.state().doc(), 5);
    let lowered_key = h.state().doc().keys().get(5).cloned().expect("key");
    h.drag_at(start);
    h.run_steps(1);
    // Toward the point under the thigh's joint, at the foot's height: closer to the hip than
    // the foot is now, so within the leg's reach.
    let thigh = inbetween_core::limb_ik::LimbChain::find(h.state().doc().skeleton(), left)
        .expect("a leg")
        .upper;
    let under_hip = glam::Vec3::new(
        before.pos[thigh].x,
        before.pos[left].y,
        before.pos[thigh].z + 0.12,
    );
    let toward = camera.project(rect, under_hip).expect("on screen") - start;
    let to = start + toward * 0.7;
    for i in 1..=5 {
        h.hover_at(start + (to - start) * (i as f32 / 5.0));
        h.run_steps(1);
    }
    h.drop_at(to);
    h.run_steps(2);
    assert_eq!(
        h.state().viewport.camera.yaw_rad,
        camera.yaw_rad,
        "the camera did not orbit"
    );
    let doc = h.state().doc();
    assert!(doc.keys().contains(5), "the drag keyed the playhead");
    let key = doc.keys().get(5).expect("key");
    let (after, _) = inbetween_editor::backend::fk_local_frame(doc.skeleton(), key);
    // The foot is on its level, under the cursor.
    let expected = camera
        .pointer_on_plane(rect, to, before.pos[left], glam::Vec3::Y)
        .expect("the ground under the cursor");
    assert!(
        after[left].distance(expected) < 2e-3,
        "the foot is at {} not {expected}",
        after[left]
    );
    assert!(
        after[right].distance(before.pos[right]) < 1e-4,
        "the other foot stays"
    );
    h.get_by_label("Undo").click();
    h.run_steps(2);
    assert_eq!(
        h.state().doc().keys().get(5),
        Some(&lowered_key),
        "one undo reverts the whole drag"
    );
    h.get_by_label("Undo").click();
    h.run_steps(2);
    assert_eq!(key_frames(&h), undo_keys);
}

/// In the side view the elbow's bend plane is the view plane: a pole moved in it swings
/// nothing. The drag swings the plane about the arm, so the pose and the handle follow the
/// pointer; the handle lies off the rotate rings' lines.
#[test]
fn drag_the_pole_of_a_forearm_in_the_side_view_swings_the_elbow() {
    use inbetween_core::limb_ik::LimbChain;
    let mut h = harness();
    let frame = 10;
    h.state_mut()
        .apply(inbetween_editor::ViewCommand::SetPlayhead(frame));
    settle(&mut h);
    let doc = h.state().doc();
    let fore = doc.skeleton().find("LeftForeArm").expect("a forearm");
    let hand = doc.anatomy().expect("a body").end_effectors.left_hand;
    let chain = LimbChain::find(doc.skeleton(), hand).expect("an arm");
    h.state_mut()
        .apply(inbetween_editor::ViewCommand::SelectJoint(Some(fore)));
    h.get_by_label("Side").click();
    h.run_steps(3);
    let rect = h.get_by_label("3D viewport").rect();
    let camera = h.state().viewport.camera;
    let doc = h.state().doc();
    let key = doc.pose_to_edit(frame);
    let handle = inbetween_editor::ik::pole_handle(doc.skeleton(), &key, chain);
    let start = camera.project(rect, handle).expect("on screen");
    // Off the lines of the rings seen edge-on through the elbow (horizontal and vertical).
    let (elbow, _) = inbetween_editor::backend::fk_local_frame(doc.skeleton(), &key);
    let elbow = camera.project(rect, elbow[chain.lower]).expect("on screen");
    assert!((start.x - elbow.x).abs() > 12.0 && (start.y - elbow.y).abs() > 12.0);
    let before = key.rot_local[chain.upper];
    let hand_was = inbetween_editor::backend::fk_local_frame(doc.skeleton(), &key).0[hand];
    h.drag_at(start);
    h.run_steps(1);
    let to = start + egui::vec2(200.0, 0.0);
    for i in 1..=8 {
        h.hover_at(start + (to - start) * (i as f32 / 8.0));
        h.run_steps(1);
    }
    h.drop_at(to);
    h.run_steps(2);
    let doc = h.state().doc();
    let key = doc
        .keys()
        .get(frame)
        .cloned()
        .expect("the drag keyed the playhead");
    let turned = key.rot_local[chain.upper]
        .angle_between(before)
        .to_degrees();
    assert!(turned > 20.0, "the upper arm turned {turned:.1}°");
    let moved = camera
        .project(
            rect,
            inbetween_editor::ik::pole_handle(doc.skeleton(), &key, chain),
        )
        .expect("on screen")
        .distance(start);
    assert!(moved > 40.0, "the handle moved {moved:.0} px");
    // The hand stays where it was.
    let (after, _) = inbetween_editor::backend::fk_local_frame(doc.skeleton(), &key);
    assert!(after[hand].distance(hand_was) < 2e-3, "the hand stays");
}

/// A pin locks its foot: the keys inside it are solved to where the first key inside puts the
/// foot, so the fill holds it still over the whole pin (the keys kept their own places before,
/// and the foot crept from one to the next).
#[test]
fn a_pin_drawn_over_two_keys_holds_the_foot_still_across_them() {
    use inbetween_editor::ik;
    let mut h = harness();
    let keys = key_frames(&h);
    let (a, b) = (keys[1], keys[2]);
    let doc = h.state().doc();
    let ankle = doc.anatomy().expect("a body").end_effectors.left_ankle;
    // The second key puts the left foot 7 cm further on.
    let handles = ik::handles(doc.skeleton(), doc.anatomy().expect("a body"));
    let foot = handles
        .iter()
        .find(|x| x.joint == ankle)
        .expect("a left foot handle");
    let key_b = doc.keys().get(b).cloned().expect("key");
    let at_b = inbetween_editor::backend::fk_local_frame(doc.skeleton(), &key_b).0[ankle];
    let moved = ik::solve(
        doc.skeleton(),
        foot,
        &key_b,
        at_b + glam::Vec3::new(0.07, 0.0, 0.0),
        None,
        &[],
    );
    h.state_mut().apply(inbetween_editor::EditCommand::SetPose {
        label: "step",
        frame: b,
        pose: moved.clone(),
    });
    settle(&mut h);
    let at_a = {
        let doc = h.state().doc();
        inbetween_editor::backend::fk_local_frame(doc.skeleton(), doc.keys().get(a).expect("key")).0
            [ankle]
    };
    // Draw the pin along the L foot row, from before the first key to after the second.
    let rect = h.get_by_label("Pins").rect();
    let frames = h.state().doc().frames() as f32;
    let gutter = inbetween_editor::timeline::LABEL_GUTTER;
    let x = |f: usize| {
        rect.left() + gutter + 14.0 + (f as f32 + 0.5) * (rect.width() - gutter - 28.0) / frames
    };
    let y = rect.top() + 2.0 + 7.0;
    let (from, to) = (egui::pos2(x(a - 2), y), egui::pos2(x(b + 2), y));
    h.drag_at(from);
    h.run_steps(1);
    for i in 1..=6 {
        h.hover_at(from + (to - from) * (i as f32 / 6.0));
        h.run_steps(1);
    }
    h.drop_at(to);
    h.run_steps(2);
    settle(&mut h);
    let doc = h.state().doc();
    let pin = *doc.contacts().pins.first().expect("a pin");
    assert_eq!((pin.joint, pin.start, pin.end), (ankle, a - 2, b + 2));
    assert!(doc.keys_off_pins().is_empty(), "{:?}", doc.keys_off_pins());
    let global = doc.fill().global.clone().expect("a fill");
    let creep = (pin.start..=pin.end)
        .map(|f| global.frame_pos(f)[ankle].distance(at_a))
        .fold(0.0f32, f32::max);
    assert!(
        creep < 0.005,
        "the foot moves {:.1} cm across the pin",
        creep * 100.0
    );
    // One undo takes the pin and the solved key back.
    h.get_by_label("Undo").click();
    h.run_steps(2);
    let doc = h.state().doc();
    assert!(doc.contacts().pins.is_empty());
    assert_eq!(doc.keys().get(b), Some(&moved));
}

#[test]
fn drag_a_key_point_in_the_graph_view_changes_that_channel() {
    use inbetween_editor::graph::{Channels, key_point};
    let mut h = harness();
    let joint = h
        .state()
        .doc()
        .skeleton()
        .find("LeftForeArm")
        .expect("joint");
    h.state_mut()
        .apply(inbetween_editor::ViewCommand::SelectJoint(Some(joint)));
    h.run_steps(3);
    h.state_mut().sheet = inbetween_editor::app::Sheet::Graph;
    h.run_steps(3);
    let frame = key_frames(&h)[1];
    let rect = h.get_by_label("Curves").rect();
    let app = h.state();
    let before = app.doc().keys().get(frame).cloned().expect("key");
    // The channel furthest from 0 (channels at 0 lie on each other).
    let values = Channels::EulerZyx.values(before.rot_local[joint], before.root_pos);
    let channel = (0..3)
        .max_by(|a, b| values[*a].abs().total_cmp(&values[*b].abs()))
        .expect("three channels");
    let start = key_point(
        app.doc(),
        app.view(),
        &app.timeline,
        Channels::EulerZyx,
        rect,
        frame,
        channel,
    )
    .expect("the key's point");
    let z_before = values[channel];
    h.drag_at(start);
    h.run_steps(1);
    for i in 1..=4 {
        h.hover_at(start + egui::vec2(0.0, -10.0 * i as f32));
        h.run_steps(1);
    }
    h.drop_at(start + egui::vec2(0.0, -40.0));
    h.run_steps(2);
    let after = h.state().doc().keys().get(frame).cloned().expect("key");
    let z_after = Channels::EulerZyx.values(after.rot_local[joint], after.root_pos)[channel];
    assert!(
        z_after > z_before + 1.0,
        "z went from {z_before} to {z_after}"
    );
    assert_eq!(after.root_pos, before.root_pos);
    h.get_by_label("Undo").click();
    h.run_steps(2);
    assert_eq!(
        h.state().doc().keys().get(frame),
        Some(&before),
        "one undo step"
    );
}

/// The graph view of LeftForeArm with the key at `keys[1]` selected, filled by cubic alone
/// (no contact pass): returns the joint and the key's frame.
fn graph_of_a_selected_key(h: &mut Harness<'static, EditorApp>) -> (usize, usize) {
    use inbetween_editor::EditCommand;
    h.state_mut().apply(EditCommand::SetContactAuto(false));
    h.state_mut()
        .apply(EditCommand::SetInterpolator(FillMethod::Cubic));
    let joint = h
        .state()
        .doc()
        .skeleton()
        .find("LeftForeArm")
        .expect("joint");
    h.state_mut()
        .apply(inbetween_editor::ViewCommand::SelectJoint(Some(joint)));
    h.state_mut().sheet = inbetween_editor::app::Sheet::Graph;
    let frame = key_frames(h)[1];
    h.state_mut().apply(EditCommand::SelectKey(Some(frame)));
    settle(h);
    (joint, frame)
}

#[test]
fn drag_a_handle_in_the_graph_view_sets_a_free_tangent_and_one_undo_takes_it_back() {
    use inbetween_editor::document::TangentChannel;
    use inbetween_editor::graph::{Channels, HandleSide, handle_point};
    let mut h = harness();
    let (joint, frame) = graph_of_a_selected_key(&mut h);
    let rect = h.get_by_label("Curves").rect();
    let app = h.state();
    // The right handle nearest the middle of the plot, moved toward the middle.
    let ends: Vec<egui::Pos2> = (0..3)
        .filter_map(|c| {
            handle_point(
                app.doc(),
                app.view(),
                &app.timeline,
                Channels::EulerZyx,
                rect,
                c,
                HandleSide::Right,
            )
        })
        .collect();
    let start = ends
        .iter()
        .copied()
        .filter(|p| rect.contains(*p))
        .min_by(|a, b| {
            (a.y - rect.center().y)
                .abs()
                .total_cmp(&(b.y - rect.center().y).abs())
        })
        .unwrap_or_else(|| panic!("a handle inside the plot {rect:?}: {ends:?}"));
    let dy = if start.y > rect.center().y { -5.0 } else { 5.0 };
    let fill_before = app.doc().pose_at(frame + 2).rot_local[joint];
    assert!(
        app.doc()
            .keys()
            .meta(frame)
            .expect("key")
            .free_tangents
            .is_empty()
    );
    h.drag_at(start);
    h.run_steps(1);
    for i in 1..=4 {
        h.hover_at(start + egui::vec2(0.0, dy * i as f32));
        h.run_steps(1);
    }
    h.drop_at(start + egui::vec2(0.0, dy * 4.0));
    h.run_steps(2);
    let meta = h.state().doc().keys().meta(frame).cloned().expect("key");
    assert!(
        meta.free_tangent(TangentChannel::Rotation(joint)).is_some(),
        "the drag set a free tangent: {meta:?}"
    );
    settle(&mut h);
    let fill_after = h.state().doc().pose_at(frame + 2).rot_local[joint];
    assert!(
        fill_after.angle_between(fill_before) > 1e-3,
        "the fill follows the handle"
    );
    h.get_by_label("Undo").click();
    h.run_steps(2);
    let meta = h.state().doc().keys().meta(frame).cloned().expect("key");
    assert!(meta.free_tangents.is_empty(), "one undo step: {meta:?}");
    settle(&mut h);
    let back = h.state().doc().pose_at(frame + 2).rot_local[joint];
    assert!(
        (glam::Vec4::from(back) - glam::Vec4::from(fill_before)).length() < 1e-5,
        "the fill as it was"
    );
}

#[test]
fn a_key_set_to_flat_from_the_graphs_right_click_menu_eases_in_and_out() {
    use inbetween_editor::document::TangentMode;
    use inbetween_editor::graph::{Channels, key_point};
    let mut h = harness();
    let (joint, frame) = graph_of_a_selected_key(&mut h);
    let rect = h.get_by_label("Curves").rect();
    let app = h.state();
    let at = key_point(
        app.doc(),
        app.view(),
        &app.timeline,
        Channels::EulerZyx,
        rect,
        frame,
        0,
    )
    .expect("the key's point");
    // How far the pose has moved one frame after the key.
    let moved = |h: &Harness<'static, EditorApp>| {
        let doc = h.state().doc();
        let key = doc.keys().get(frame).cloned().expect("key");
        doc.pose_at(frame + 1)
            .rot_local
            .iter()
            .zip(&key.rot_local)
            .map(|(q, k)| q.angle_between(*k))
            .sum::<f32>()
    };
    let auto = moved(&h);
    h.hover_at(at);
    h.run_steps(1);
    for pressed in [true, false] {
        h.event(egui::Event::PointerButton {
            pos: at,
            button: egui::PointerButton::Secondary,
            pressed,
            modifiers: Modifiers::NONE,
        });
        h.run_steps(1);
    }
    h.run_steps(2);
    h.get_by_label("Flat").click();
    h.run_steps(2);
    assert_eq!(
        h.state().doc().keys().meta(frame).map(|m| m.tangent),
        Some(TangentMode::Flat)
    );
    settle(&mut h);
    let flat = moved(&h);
    assert!(flat < auto * 0.7, "eases out of the key: {flat} vs {auto}");
    let _ = joint;
}

#[test]
fn fix_a_role_in_the_body_map_panel_and_keep_the_map() {
    let mut h = harness();
    h.get_by_label("Model").click();
    h.run_steps(2);
    h.get_by_label("Body map…").click();
    h.run_steps(3);
    assert!(h.state().body_map_panel.open);
    h.get_by_label("The roles are guessed from the joint names.");
    // Give the left hand role to the forearm: the map no longer reads as a body.
    let forearm = h
        .state()
        .doc()
        .skeleton()
        .find("LeftForeArm")
        .expect("joint");
    h.state_mut()
        .apply(inbetween_editor::ViewCommand::SelectJoint(Some(forearm)));
    h.run_steps(2);
    h.state_mut()
        .body_map_panel
        .assign(inbetween_editor::bodymap::Role::Head, None);
    h.run_steps(2);
    h.get_by_label_contains("Missing: head");
    // Put the head back through the panel: select it, press its Set.
    let head = h.state().doc().skeleton().find("Head").expect("joint");
    h.state_mut()
        .apply(inbetween_editor::ViewCommand::SelectJoint(Some(head)));
    h.run_steps(2);
    h.get_all_by_label("Set")
        .nth(2)
        .expect("the head's Set")
        .click();
    h.run_steps(2);
    h.get_by_label_contains("Complete");
    h.get_by_label("Apply").click();
    h.run_steps(3);
    let app = h.state();
    assert!(app.doc().body_map().is_some(), "read with the map");
    let store = app.body_map_store.clone().expect("a test store");
    let kept =
        inbetween_io::body_maps::load_stored(&store, app.doc().skeleton()).expect("readable");
    assert_eq!(kept.as_ref(), app.doc().body_map(), "kept for the skeleton");
    h.get_by_label("Use the guess").click();
    h.run_steps(2);
    assert!(h.state().doc().body_map().is_none());
    assert_eq!(
        inbetween_io::body_maps::load_stored(&store, h.state().doc().skeleton()).expect("ok"),
        None
    );
}

#[test]
fn a_skeleton_that_is_not_read_as_a_body_opens_the_body_map_panel() {
    let dir = std::env::temp_dir().join(format!("inbetween-chain-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let path = dir.join("chain.bvh");
    std::fs::write(
        &path,
        "HIERARCHY\nROOT A\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n JOINT B\n {\n  OFFSET 0 10 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  End Site\n  {\n   OFFSET 0 10 0\n  }\n }\n}\nMOTION\nFrames: 2\nFrame Time: 0.0333333\n0 0 0 0 0 0 0 0 0\n0 1 0 0 0 0 10 0 0\n",
    )
    .expect("write");
    let mut h = harness();
    h.state_mut().begin_import(&path);
    h.run_steps(3);
    h.get_by_role_and_label(egui::accesskit::Role::Button, "Import")
        .click();
    h.run_steps(3);
    settle(&mut h);
    assert!(h.state().doc().anatomy().is_none(), "a chain is not a body");
    assert!(
        h.state().body_map_panel.open,
        "the panel asks for the roles"
    );
    h.get_by_label("The guess could not find a body: give the roles below, then Apply.");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A left click at `pos`.
fn click_at(h: &mut Harness<'static, EditorApp>, pos: egui::Pos2) {
    h.hover_at(pos);
    h.run_steps(1);
    for pressed in [true, false] {
        h.event(egui::Event::PointerButton {
            pos,
            button: egui::PointerButton::Primary,
            pressed,
            modifiers: Modifiers::NONE,
        });
        h.run_steps(1);
    }
    h.run_steps(1);
}

/// The dope sheet's rect and the x of frame `f` in it (the timeline's axis).
fn sheet_x(h: &Harness<'static, EditorApp>, f: usize) -> (egui::Rect, f32) {
    let rect = h.get_by_label("Key sheet").rect();
    let frames = h.state().doc().frames() as f32;
    let gutter = inbetween_editor::timeline::LABEL_GUTTER;
    let left = rect.left() + gutter + 14.0;
    let width = rect.width() - gutter - 28.0;
    (rect, left + (f as f32 + 0.5) * width / frames)
}

#[test]
fn an_open_group_lists_its_joints_in_the_label_column_and_scrolls_inside_the_sheet() {
    let mut h = harness();
    let viewport = h.get_by_label("3D viewport").rect();
    let (sheet, x0) = sheet_x(&h, 0);
    let gutter = inbetween_editor::timeline::LABEL_GUTTER;
    assert!(
        x0 - 7.0 > sheet.left() + gutter,
        "frame 0's key column ({x0}) is right of the label column"
    );
    // The timeline puts frame 0 at the same x.
    let timeline = h.get_by_label("Timeline").rect();
    assert!((timeline.left() - sheet.left()).abs() < 1.0);
    // Open "Left arm" by a click on its name, then every other group.
    let row = h.get_by_label("Left arm row").rect();
    click_at(&mut h, egui::pos2(row.left() + 30.0, row.center().y));
    assert_eq!(h.state().dope_sheet.expanded.len(), 1);
    for g in inbetween_editor::backend::BodyGroup::ALL {
        h.state_mut().dope_sheet.expanded.insert(Some(g));
    }
    h.run_steps(2);
    let after = h.get_by_label("3D viewport").rect();
    assert_eq!(
        after, viewport,
        "opening groups leaves the viewport as it was"
    );
    // The joint rows lie below the panel's bottom, to be scrolled to: the sheet kept its size.
    let arm = h
        .state()
        .doc()
        .skeleton()
        .find("LeftForeArm")
        .expect("joint");
    let name = &h.state().doc().skeleton().joint(arm).name;
    assert!(h.query_by_label(&format!("{name} row")).is_some());
    let timeline_now = h.get_by_label("Timeline").rect();
    assert_eq!(timeline_now, timeline, "the timeline stays where it was");
}

#[test]
fn box_select_keys_in_the_dope_sheet_and_move_them_in_one_undo_step() {
    let mut h = harness();
    let keys = key_frames(&h);
    let (a, b) = (keys[1], keys[2]);
    let (rect, xa) = sheet_x(&h, a);
    let row_y = rect.top() + 2.0 + 8.0;
    // A box around the two keys on the summary row.
    // (Starting a frame before the first key: a press on a key moves it instead.)
    let (_, before_a) = sheet_x(&h, a - 1);
    let (_, after_b) = sheet_x(&h, b + 1);
    let from = egui::pos2(before_a, rect.top() + 1.0);
    let to = egui::pos2(after_b, row_y + 5.0);
    h.drag_at(from);
    h.run_steps(1);
    h.hover_at(egui::pos2((from.x + to.x) * 0.5, row_y));
    h.run_steps(1);
    h.drop_at(to);
    h.run_steps(2);
    let parts = h.state().dope_sheet.parts(h.state().doc());
    assert_eq!(
        parts.iter().map(|p| p.frame).collect::<Vec<_>>(),
        vec![a, b],
        "both keys selected"
    );
    // Drag the first of them 3 frames later: both move.
    let (_, xa3) = sheet_x(&h, a + 3);
    h.drag_at(egui::pos2(xa, row_y));
    h.run_steps(1);
    h.hover_at(egui::pos2((xa + xa3) * 0.5, row_y));
    h.run_steps(1);
    h.drop_at(egui::pos2(xa3, row_y));
    h.run_steps(2);
    let moved = key_frames(&h);
    assert!(
        moved.contains(&(a + 3)) && moved.contains(&(b + 3)),
        "{moved:?}"
    );
    assert!(!moved.contains(&a) && !moved.contains(&b));
    h.get_by_label("Undo").click();
    h.run_steps(2);
    assert_eq!(key_frames(&h), keys, "one undo puts both back");
}

#[test]
fn retime_selected_keys_about_the_playhead() {
    let mut h = harness();
    let keys = key_frames(&h);
    let pivot = keys[1];
    h.state_mut()
        .apply(inbetween_editor::ViewCommand::SetPlayhead(pivot));
    h.run_steps(2);
    let (rect, xa) = sheet_x(&h, keys[2]);
    let row_y = rect.top() + 2.0 + 8.0;
    click_at(&mut h, egui::pos2(xa, row_y));
    assert_eq!(h.state().dope_sheet.parts(h.state().doc()).len(), 1);
    h.get_by_role_and_label(egui::accesskit::Role::SpinButton, "Retime ×")
        .set_value_accesskit(0.5);
    h.run_steps(2);
    h.get_by_label("Retime").click();
    h.run_steps(2);
    let expected = pivot + (keys[2] - pivot) / 2;
    let now = key_frames(&h);
    assert!(now.contains(&expected), "{now:?} has {expected}");
    assert!(!now.contains(&keys[2]));
    let selected: Vec<usize> = h
        .state()
        .dope_sheet
        .parts(h.state().doc())
        .iter()
        .map(|p| p.frame)
        .collect();
    assert_eq!(selected, vec![expected], "the selection moves with the key");
}

/// Clicks the summary row's key at `frame`, which selects it.
fn select_summary_key(h: &mut Harness<'static, EditorApp>, frame: usize) {
    let (rect, x) = sheet_x(h, frame);
    click_at(h, egui::pos2(x, rect.top() + 2.0 + 8.0));
}

#[test]
fn retime_by_two_keeps_the_selection_lengthens_the_clip_and_leaves_no_key_a_frame_from_another() {
    let mut h = harness();
    let keys = key_frames(&h);
    let frames = h.state().doc().frames();
    let (k2, k3) = (keys[2], keys[3]);
    // ×2 about this pivot takes k2 to a frame before k3, which stays.
    let pivot = 2 * k2 + 1 - k3;
    h.state_mut()
        .apply(inbetween_editor::ViewCommand::SetPlayhead(pivot));
    h.run_steps(2);
    select_summary_key(&mut h, k2);
    let last = *keys.last().expect("keys");
    h.state_mut()
        .dope_sheet
        .selected
        .insert((last, inbetween_editor::dopesheet::Row::Summary));
    assert_eq!(h.state().dope_sheet.parts(h.state().doc()).len(), 2);
    h.get_by_label("Retime").click();
    h.run_steps(2);
    let now = key_frames(&h);
    assert!(
        !now.contains(&(k3 - 1)),
        "{now:?}: no key a frame before {k3}"
    );
    assert!(now.contains(&k3) && !now.contains(&k2), "{now:?}");
    for w in now.windows(2) {
        assert!(w[1] - w[0] > 1, "{now:?}: keys a frame apart");
    }
    // The last key lands past the old end: the clip grows to hold it.
    let moved_last = 2 * last - pivot;
    assert_eq!(now.last(), Some(&moved_last));
    assert_eq!(h.state().doc().frames(), (moved_last + 1).max(frames));
    let selected: Vec<usize> = h
        .state()
        .dope_sheet
        .parts(h.state().doc())
        .iter()
        .map(|p| p.frame)
        .collect();
    assert_eq!(
        selected,
        vec![k3, moved_last],
        "the selection follows the keys"
    );
    let message = h.state().doc().message().expect("a note").text.clone();
    assert!(
        message.contains(&format!("joined the key at {k3}")),
        "{message}"
    );
    // One undo puts the keys and the length back.
    h.key_press_modifiers(Modifiers::COMMAND, Key::Z);
    h.run_steps(2);
    assert_eq!(key_frames(&h), keys);
    assert_eq!(h.state().doc().frames(), frames);
}

#[test]
fn a_key_of_one_joint_gives_the_interpolator_a_whole_pose() {
    let mut h = harness();
    let joint = h
        .state()
        .doc()
        .skeleton()
        .find("LeftForeArm")
        .expect("joint");
    let keys = key_frames(&h);
    let at = keys[1] + 3;
    h.state_mut()
        .apply(inbetween_editor::ViewCommand::SetPlayhead(at));
    h.state_mut()
        .apply(inbetween_editor::ViewCommand::SelectJoint(Some(joint)));
    settle(&mut h);
    let before = h.state().doc().pose_at(at);
    h.get_by_label("Key…").click();
    h.run_steps(2);
    h.get_by_label_contains("Selected joint").click();
    h.run_steps(2);
    assert_eq!(h.state().doc().keys().key_joints(at), Some(vec![joint]));
    settle(&mut h);
    // The fill is a whole pose there: the other joints keep what their own keys give.
    let filled = h.state().doc().pose_at(at);
    assert_eq!(filled.rot_local.len(), before.rot_local.len());
    let other = h.state().doc().skeleton().find("RightArm").expect("joint");
    assert!(
        filled.rot_local[other].angle_between(before.rot_local[other]) < 0.05,
        "the right arm follows its own keys"
    );
    assert!(filled.rot_local.iter().all(|q| q.is_finite()));
}

#[test]
fn an_interval_set_to_hold_from_its_right_click_menu_holds_the_pose() {
    let mut h = harness();
    // The fill alone (the contact pass would correct the legs after it).
    h.state_mut()
        .apply(inbetween_editor::EditCommand::SetContactAuto(false));
    let keys = key_frames(&h);
    let (a, b) = (keys[1], keys[2]);
    let (rect, xa) = sheet_x(&h, a);
    let (_, xb) = sheet_x(&h, b);
    let row_y = rect.top() + 2.0 + 8.0;
    // Right-click between the two keys on the summary row.
    let at = egui::pos2((xa + xb) * 0.5, row_y);
    h.hover_at(at);
    h.run_steps(1);
    for pressed in [true, false] {
        h.event(egui::Event::PointerButton {
            pos: at,
            button: egui::PointerButton::Secondary,
            pressed,
            modifiers: Modifiers::NONE,
        });
        h.run_steps(1);
    }
    h.run_steps(2);
    h.get_by_label("Hold").click();
    h.run_steps(2);
    assert_eq!(
        h.state()
            .doc()
            .keys()
            .meta(a)
            .and_then(|m| m.method_to_next),
        Some(FillMethod::Hold)
    );
    settle(&mut h);
    let doc = h.state().doc();
    let key = doc.keys().get(a).cloned().expect("key");
    for f in a..b {
        let pose = doc.pose_at(f);
        for (q, k) in pose.rot_local.iter().zip(&key.rot_local) {
            assert!(q.angle_between(*k) < 1e-3, "frame {f} holds the key's pose");
        }
    }
    // The other intervals keep the clip's method: the frame after `b` moves.
    let next = doc.pose_at(b + 1);
    let at_b = doc.keys().get(b).expect("key");
    assert!(
        next.rot_local
            .iter()
            .zip(&at_b.rot_local)
            .any(|(q, k)| q.angle_between(*k) > 1e-3)
    );
    // The status names both methods the fill used.
    let clip = h.state().doc().interpolator().label();
    h.run_steps(1);
    assert!(
        h.query_by_label_contains(&format!("filled with {clip} + Hold in"))
            .is_some(),
        "the status names the hold"
    );
}
