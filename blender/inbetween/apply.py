# SPDX-License-Identifier: MIT OR Apache-2.0
"""Writes a fill back: a copy of the user's action with the in-betweens keyed on every frame of
the range (the user's own key points kept as they were), made the armature's action. The user's
action is left untouched and kept with a fake user, so it survives saving without users."""

from . import convention
from .keys import _value

import bpy

SUFFIX = ".inbetween"
# Keyframe interpolation as `foreach_set` takes it: the enum item's value.
LINEAR = bpy.types.Keyframe.bl_rna.properties["interpolation"].enum_items["LINEAR"].value

# A bone that has no curves of its own gets them only where the fill moves it (the contact pass).
MOVED = 1e-6


def _insert(fc, points):
    """Adds (frame, value) points to `fc` in one go, LINEAR into the next frame."""
    if not points:
        return
    kp = fc.keyframe_points
    n0, k = len(kp), len(points)
    kp.add(k)
    n = n0 + k
    frames = [float(f) for f, _ in points]
    values = [float(v) for _, v in points]
    for attr in ("co", "handle_left", "handle_right"):
        arr = [0.0] * (2 * n)
        kp.foreach_get(attr, arr)
        arr[2 * n0 :: 2] = frames
        arr[2 * n0 + 1 :: 2] = values
        kp.foreach_set(attr, arr)
    kinds = [0] * n
    kp.foreach_get("interpolation", kinds)
    kinds[n0:] = [LINEAR] * k
    kp.foreach_set("interpolation", kinds)
    fc.update()


def _curve(action, data_path, index, group):
    fc = action.fcurves.find(data_path, index=index)
    if fc is None:
        fc = action.fcurves.new(data_path, index=index, action_group=group)
    return fc


def write_back(req, motion):
    """Makes the new action from the filled `motion` (a `bvh.Motion`) and assigns it. Returns it."""
    names = [j.name for j in req.joints]
    if motion.names != names:
        raise RuntimeError("the program's answer names other joints than were sent")
    if motion.frames != req.frames:
        raise RuntimeError(f"the program's answer has {motion.frames} frames, {req.frames} were asked for")
    obj, action = req.obj, req.action
    a, b = req.range
    frames = range(a, b + 1)
    # Every value first: nothing is created unless all of it can be.
    plans = []
    for j in req.joints:
        bone_name = j.bone.name
        pb = obj.pose.bones[bone_name]
        mode = pb.rotation_mode
        prop, n = convention.channel_property(mode)
        keyed = req.keyed.get(bone_name, set())
        own = req.curves.get(bone_name, {})
        values = []
        prev = None
        for f in frames:
            if f in keyed or prev is None:
                # Continuous with the user's own curve where it has a key.
                prev = _value(obj, req.curves, bone_name, prop, n, f)
            q = motion.rotations[j.name][f - req.start]
            v = convention.channels_of(mode, req.frame.to_blender_rotation(j.rest_frame, q), prev)
            values.append(v)
            prev = v
        if own.get(prop) or _moved(obj, bone_name, prop, n, values):
            plans.append((bone_name, prop, n, values))
        if j.parent is None:
            values = [tuple(req.frame.root_location(j.bone, motion.root_positions[f - req.start])) for f in frames]
            if own.get("location") or _moved(obj, bone_name, "location", 3, values):
                plans.append((bone_name, "location", 3, values))

    base = action.name[: -len(SUFFIX)] if action.name.endswith(SUFFIX) else action.name
    new = action.copy()
    new.name = base + SUFFIX
    try:
        for bone_name, prop, n, values in plans:
            path = f'pose.bones["{_escape(bone_name)}"].{prop}'
            for i in range(n):
                fc = _curve(new, path, i, bone_name)
                have = {round(p.co.x) for p in fc.keyframe_points}
                _insert(fc, [(f, v[i]) for f, v in zip(frames, values) if f not in have])
    except Exception:
        new.user_clear()
        bpy.data.actions.remove(new)
        raise
    action.use_fake_user = True
    obj.animation_data.action = new
    return new


def _moved(obj, bone_name, prop, n, values):
    rest = list(getattr(obj.pose.bones[bone_name], prop))
    return any(max(abs(x - y) for x, y in zip(v, rest[:n])) > MOVED for v in values)


def _escape(name):
    return name.replace("\\", "\\\\").replace('"', '\\"')
