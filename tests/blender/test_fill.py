# SPDX-License-Identifier: MIT OR Apache-2.0
"""The Blender add-on end to end, run by Blender headless:

    INBETWEEN_BIN=target/debug/inbetween INBETWEEN_ADDON_DIR=blender \
    blender -b --factory-startup --python-exit-code 1 --python tests/blender/test_fill.py

(`cargo test --test blender` runs it so.) It writes a BVH clip with `inbetween interpolate
default` (the bundled character's wave), imports it with Blender's BVH importer, keeps every 10th
frame as keys, fills through `bpy.ops.inbetween.fill` and compares every filled frame, after
Blender's own FK, with Blender's import of `inbetween interpolate CLIP --every 10` on the same
keys. With INBETWEEN_DATA (default ../shared/data) holding cmu_daz/, a CMU clip is checked too.
Any failed check raises, so Blender exits 1.
"""

import os
import subprocess
import sys
import tempfile
import time

import addon_utils
import bpy

TOLERANCE_M = 1e-4
BIN = os.environ["INBETWEEN_BIN"]
ADDON_DIR = os.environ.get("INBETWEEN_ADDON_DIR") or os.path.join(os.path.dirname(__file__), "..", "..", "blender")
WORK = os.environ.get("INBETWEEN_TEST_DIR") or tempfile.mkdtemp(prefix="inbetween-blender-test-")
os.makedirs(WORK, exist_ok=True)
STARTED = time.monotonic()


def log(*args):
    print(f"[{time.monotonic() - STARTED:6.1f} s]", *args, flush=True)


def check(condition, message):
    if not condition:
        raise AssertionError(message)
    log("ok:", message)


def program(*args):
    out = subprocess.run([BIN, *args], capture_output=True, text=True)
    if out.returncode != 0:
        raise AssertionError(f"inbetween {' '.join(args)} failed: {out.stderr}")
    return out


def enable_addon():
    sys.path.insert(0, os.path.abspath(ADDON_DIR))
    mod = addon_utils.enable("inbetween", default_set=True, handle_error=None)
    check(mod is not None, "the add-on enables")
    prefs = bpy.context.preferences.addons["inbetween"].preferences
    prefs.binary_path = BIN
    check(hasattr(bpy.ops.inbetween, "fill"), "bpy.ops.inbetween.fill is registered")
    panels = [getattr(bpy.types, n, None) for n in ("INBETWEEN_PT_dopesheet", "INBETWEEN_PT_graph")]
    check([p.bl_space_type for p in panels if p] == ["DOPESHEET_EDITOR", "GRAPH_EDITOR"],
          "the panel is registered in the Dope Sheet and the Graph Editor")
    return mod


def clear_scene():
    for obj in list(bpy.data.objects):
        bpy.data.objects.remove(obj)
    for action in list(bpy.data.actions):
        bpy.data.actions.remove(action)
    for arm in list(bpy.data.armatures):
        bpy.data.armatures.remove(arm)


def patch_bvh_importer():
    """Debian's Blender 3.4 runs Python 3.11, where the BVH importer's `open(path, 'rU')` is
    refused; its module gets an `open` that drops the `U`."""
    import builtins

    import io_anim_bvh.import_bvh as importer

    def open_without_u(file, mode="r", *args, **kwargs):
        return builtins.open(file, mode.replace("U", ""), *args, **kwargs)

    importer.open = open_without_u


def import_bvh(path, name, rotate_mode="NATIVE", scale=1.0):
    if bpy.context.view_layer.objects:
        bpy.ops.object.select_all(action="DESELECT")
    bpy.ops.import_anim.bvh(
        filepath=path,
        rotate_mode=rotate_mode,
        global_scale=scale,
        update_scene_fps=True,
        update_scene_duration=True,
    )
    obj = bpy.context.active_object
    obj.name = name
    obj.animation_data.action.name = name + " keys"
    return obj


def keep_every(obj, every):
    """Deletes every key but those on every `every`-th frame from the first, and the last."""
    action = obj.animation_data.action
    first, last = (round(v) for v in action.frame_range)
    for fc in action.fcurves:
        kp = fc.keyframe_points
        for p in reversed(list(kp)):
            f = round(p.co.x)
            if (f - first) % every != 0 and f != last:
                kp.remove(p, fast=True)
        fc.update()
    return first, last


def world_points(obj):
    """Every bone's head and tail in world space (Blender's FK at the current frame)."""
    mw = obj.matrix_world
    out = {}
    for pb in obj.pose.bones:
        out[pb.name + ":head"] = mw @ pb.head
        out[pb.name + ":tail"] = mw @ pb.tail
    return out


def max_difference(filled, reference, frames, transform=None, skip=()):
    """The largest distance between matching bone points over `frames`, and where."""
    scene = bpy.context.scene
    worst, where = 0.0, None
    for f in frames:
        scene.frame_set(f)
        a = world_points(filled)
        b = world_points(reference)
        for key, p in b.items():
            if key.split(":")[0] in skip:
                continue
            q = transform @ p if transform is not None else p
            d = (a[key] - q).length
            if d > worst:
                worst, where = d, (f, key)
    return worst, where


def reference(clip, name, method, contacts, every=10, window=None, units="m", scale=1.0):
    """Blender's import of `inbetween interpolate CLIP --every N` (written in the clip's units)."""
    out = os.path.join(WORK, f"{name}.bvh")
    args = ["interpolate", clip, "--every", str(every), "--method", method, "--contacts", contacts]
    args += ["--units", units, "--floor", "file", "-o", out]
    if window:
        args += ["--window", window]
    program(*args)
    return import_bvh(out, name, scale=scale)


def snapshot(action):
    from inbetween import keys

    return keys.action_fingerprint(action)


def fill(obj, **kwargs):
    bpy.ops.object.select_all(action="DESELECT")
    bpy.context.view_layer.objects.active = obj
    obj.select_set(True)
    before = obj.animation_data.action
    shot = snapshot(before)
    n_actions = len(bpy.data.actions)
    started = time.monotonic()
    result = bpy.ops.inbetween.fill(**kwargs)
    took = time.monotonic() - started
    check(result == {"FINISHED"}, f"fill {kwargs or '(defaults)'} on {obj.name} finishes ({took:.2f} s)")
    after = obj.animation_data.action
    check(after is not before and after.name.startswith(before.name.split(".inbetween")[0]), f"a new action {after.name}")
    check(len(bpy.data.actions) == n_actions + 1, "exactly one action was added")
    check(snapshot(before) == shot, f"the user's action {before.name} is unchanged")
    check(before.use_fake_user, f"{before.name} keeps a fake user")
    return before, after


def case_bundled():
    clip = os.path.join(WORK, "wave.bvh")
    program("interpolate", "default", "--method", "cubic", "-o", clip)
    obj = import_bvh(clip, "Wave")
    first, last = keep_every(obj, 10)
    frames = range(first, last + 1)
    keys_action = obj.animation_data.action
    log(f"clip: {len(obj.pose.bones)} bones, frames {first}–{last}, keys every 10")

    # The model lookup, as the program does it.
    bpy.context.view_layer.objects.active = obj
    check(bpy.ops.inbetween.find_model() == {"FINISHED"}, "find_model runs")
    s = bpy.context.scene.inbetween
    check(s.model_found == "FOUND", f"a model fits the bundled character: {s.model_status}")

    # Cubic, no contacts, the whole action.
    ref = reference(clip, "ref_cubic", "cubic", "none")
    _, filled = fill(obj, method="CUBIC", contacts=False)
    d, where = max_difference(obj, ref, frames)
    check(d < TOLERANCE_M, f"cubic: filled frames within {TOLERANCE_M} m of `inbetween interpolate` (max {d:.2e} m at {where})")
    RESULTS["cubic"] = d

    # Defaults (PC-MRL with contacts) from the user's own action again.
    obj.animation_data.action = keys_action
    ref = reference(clip, "ref_pcmrl", "pcmrl", "auto")
    fill(obj)
    d, where = max_difference(obj, ref, frames)
    check(d < TOLERANCE_M, f"defaults (PC-MRL + contacts): within {TOLERANCE_M} m (max {d:.2e} m at {where})")
    RESULTS["pcmrl+contacts"] = d

    # A partial key: the left forearm's key at the fourth key frame deleted.
    obj.animation_data.action = keys_action.copy()
    partial_action = obj.animation_data.action
    partial_action.name = "Wave partial"
    gap = first + 30
    for fc in partial_action.fcurves:
        if fc.data_path.startswith('pose.bones["LeftForeArm"].'):
            for p in list(fc.keyframe_points):
                if round(p.co.x) == gap:
                    fc.keyframe_points.remove(p)
    from inbetween import keys as addon_keys

    req = addon_keys.build_request(bpy.context, obj, False)
    doc = __import__("json").loads(req.keys_json)
    key = next(k for k in doc["keys"] if k["frame"] == gap - first)
    check(key.get("partial") is True and "LeftForeArm" not in key["rotations"] and "Hips" in key["rotations"],
          "a bone without a key on a key frame makes a partial key without it")
    fill(obj, method="CUBIC", contacts=False)
    d, where = max_difference(obj, ref_cubic_obj(), [gap], skip={"LeftForeArm", "LeftHand"})
    check(d < TOLERANCE_M, f"partial key: the keyed bones hit their key (max {d:.2e} m)")

    # Quaternion bones, a moved and scaled object, LERP between two selected keys.
    quat = import_bvh(clip, "Wave quaternions", rotate_mode="QUATERNION")
    keep_every(quat, 10)
    quat.location = (1.0, 2.0, 0.0)
    quat.scale = (2.0, 2.0, 2.0)
    bpy.context.view_layer.update()
    lo, hi = first + 20, first + 50
    for fc in quat.animation_data.action.fcurves:
        for p in fc.keyframe_points:
            p.select_control_point = round(p.co.x) in (lo, hi)
    ref = reference(clip, "ref_lerp", "lerp", "none")
    before, after = fill(quat, method="LERP", contacts=False, frame_range="SELECTED")
    d, where = max_difference(quat, ref, range(lo, hi + 1), transform=quat.matrix_world.copy())
    check(d < TOLERANCE_M * 2, f"LERP between selected keys, quaternion bones, object moved and scaled ×2: max {d:.2e} m at {where}")
    RESULTS["lerp, selected, quaternions, scaled"] = d
    outside = [f for f in frames if f < lo or f > hi]
    quat.animation_data.action = before
    bpy.context.view_layer.update()
    want = {}
    for f in outside:
        bpy.context.scene.frame_set(f)
        want[f] = world_points(quat)
    quat.animation_data.action = after
    worst = 0.0
    for f in outside:
        bpy.context.scene.frame_set(f)
        got = world_points(quat)
        worst = max(worst, max((got[k] - want[f][k]).length for k in got))
    check(worst < 1e-6, f"frames outside the selected keys are as the user's action had them (max {worst:.1e})")

    # No model: a renamed bone makes a skeleton no model was trained for.
    other = import_bvh(clip, "Renamed")
    keep_every(other, 10)
    other.data.bones["Spine"].name = "Spine_renamed"
    bpy.ops.object.select_all(action="DESELECT")
    bpy.context.view_layer.objects.active = other
    action = other.animation_data.action
    shot = snapshot(action)
    n_actions = len(bpy.data.actions)
    try:
        bpy.ops.inbetween.fill(method="PCMRL")
        raise AssertionError("PC-MRL on a skeleton without a model should fail")
    except RuntimeError as e:
        message = str(e)
    said = message.lower()
    check("no learned model" in said and "bundled character" in said and "adapt" in said,
          f"PC-MRL without a model says so and offers the bundled character and Adapt: {message.strip()}")
    check(other.animation_data.action == action and snapshot(action) == shot and len(bpy.data.actions) == n_actions,
          "a failed fill changes nothing")
    check(bpy.ops.inbetween.find_model() == {"FINISHED"} and bpy.context.scene.inbetween.model_found == "NONE",
          "find_model reports no model for it")


def ref_cubic_obj():
    return bpy.data.objects["ref_cubic"]


def case_bundled_character():
    """The route for a rig without a model: the bundled character, keyed every 10 frames."""
    n = len(bpy.data.objects)
    check(bpy.ops.inbetween.add_bundled_character() == {"FINISHED"}, "add_bundled_character runs")
    obj = bpy.context.active_object
    check(obj is not None and obj.type == "ARMATURE" and len(bpy.data.objects) == n + 1,
          f"it adds one armature ({obj.name if obj else None})")
    frames = sorted({round(p.co.x) for fc in obj.animation_data.action.fcurves for p in fc.keyframe_points})
    check(frames == [1, 11, 21, 31, 41, 51, 61, 71, 72], f"its wave is keyed every 10 frames: {frames}")
    check(bpy.ops.inbetween.find_model() == {"FINISHED"} and bpy.context.scene.inbetween.model_found == "FOUND",
          f"its model is found: {bpy.context.scene.inbetween.model_status}")
    fill(obj)


def expect_failure(obj, needle, **kwargs):
    """A fill of `obj` that must stop with a message containing `needle` and change nothing."""
    bpy.ops.object.select_all(action="DESELECT")
    bpy.context.view_layer.objects.active = obj
    action = obj.animation_data.action
    shot = snapshot(action)
    n_actions = len(bpy.data.actions)
    try:
        bpy.ops.inbetween.fill(**kwargs)
        raise AssertionError(f"the fill of {obj.name} should have failed ({needle})")
    except RuntimeError as e:
        message = str(e).strip()
    check(needle.lower() in message.lower(), f"the fill stops saying: {message}")
    check(obj.animation_data.action == action and snapshot(action) == shot and len(bpy.data.actions) == n_actions,
          "and changes nothing")


def case_errors():
    # Two root bones: Inbetween's skeletons have one.
    arm = bpy.data.armatures.new("Two roots")
    obj = bpy.data.objects.new("Two roots", arm)
    bpy.context.scene.collection.objects.link(obj)
    bpy.context.view_layer.objects.active = obj
    bpy.ops.object.mode_set(mode="EDIT")
    for name, x in (("a", 0.0), ("b", 1.0)):
        bone = arm.edit_bones.new(name)
        bone.head, bone.tail = (x, 0.0, 0.0), (x, 0.0, 1.0)
    bpy.ops.object.mode_set(mode="OBJECT")
    for f in (1, 11):
        obj.pose.bones["a"].keyframe_insert("rotation_quaternion", frame=f)
    expect_failure(obj, "2 root bones", method="CUBIC")
    # A program path that is no program.
    wave = bpy.data.objects["Wave"]
    wave.animation_data.action = bpy.data.actions["Wave keys"]
    prefs = bpy.context.preferences.addons["inbetween"].preferences
    prefs.binary_path = os.path.join(WORK, "no-such-program")
    expect_failure(wave, "is not an executable file", method="CUBIC")
    prefs.binary_path = BIN


def case_cmu():
    data = os.environ.get("INBETWEEN_DATA") or os.path.join(os.path.dirname(__file__), "..", "..", "..", "shared", "data")
    folder = os.path.join(data, "cmu_daz")
    clips = sorted(f for f in os.listdir(folder) if f.endswith(".bvh")) if os.path.isdir(folder) else []
    if not clips:
        log(f"skipped the CMU clip: no {folder}/*.bvh (set INBETWEEN_DATA)")
        return
    clip = os.path.join(folder, "02_01.bvh" if "02_01.bvh" in clips else clips[0])
    # The clip is in centimetres: imported in metres, as an animator would. 241 frames keep the
    # check short.
    obj = import_bvh(clip, "CMU", scale=0.01)
    action = obj.animation_data.action
    for fc in action.fcurves:
        kp = fc.keyframe_points
        for p in reversed(list(kp)):
            if round(p.co.x) > 241:
                kp.remove(p, fast=True)
        fc.update()
    first, last = keep_every(obj, 10)
    log(f"CMU clip {os.path.basename(clip)}: {len(obj.pose.bones)} bones, frames {first}–{last}")
    ref = reference(clip, "ref_cmu", "cubic", "none", window=f"0,{last - first + 1}", units="cm", scale=0.01)
    fill(obj, method="CUBIC", contacts=False)
    d, where = max_difference(obj, ref, range(first, last + 1))
    check(d < TOLERANCE_M, f"CMU clip, cubic: within {TOLERANCE_M} m (max {d:.2e} m at {where})")
    RESULTS["cmu cubic"] = d


RESULTS = {}


def main():
    clear_scene()
    addon_utils.enable("io_anim_bvh")
    patch_bvh_importer()
    enable_addon()
    case_bundled()
    case_bundled_character()
    case_errors()
    case_cmu()
    for name, d in RESULTS.items():
        log(f"max position difference, {name}: {d:.2e} m")
    log(f"ALL BLENDER CHECKS PASSED in {time.monotonic() - STARTED:.1f} s")


main()
