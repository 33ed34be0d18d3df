# SPDX-License-Identifier: MIT OR Apache-2.0
"""An armature and its action as Inbetween's inputs: the skeleton as a BVH file (the rest pose,
no frames) and the action's keys as keyframe JSON (docs/KEYS.md), one key per keyed frame,
holding the bones keyed there (a partial key where some bones are not keyed)."""

import json
import re

from . import convention
from .convention import ConventionError

BONE_PATH = re.compile(r'^pose\.bones\["((?:[^"\\]|\\.)*)"\]\.(\w+)$')


class Joint:
    """A bone as an Inbetween joint: its BVH-safe name, parent and rest frame."""

    def __init__(self, index, bone, name, parent, frame):
        self.index = index
        self.bone = bone
        self.name = name
        self.parent = parent
        self.rest_frame = frame.rest_frame(bone)


class Request:
    """What one fill sends to Inbetween and needs to write the answer back."""

    def __init__(self):
        self.obj = None
        self.action = None
        self.frame = None
        self.joints = []
        self.start = 0  # the Blender frame of Inbetween's frame 0
        self.frames = 0
        self.fps = 30.0
        self.key_frames = []  # Blender frames keyed by any bone
        self.range = (0, 0)  # Blender frames to write, both ends included
        self.keyed = {}  # bone name -> set of Blender frames where its rotation (or root location) is keyed
        self.curves = {}  # bone name -> {property: {index: fcurve}}
        self.warnings = []
        self.skeleton_bvh = ""
        self.keys_json = ""


def _unescape(name):
    return re.sub(r"\\(.)", r"\1", name)


def bone_curves(action):
    """bone name -> {property: {array index: fcurve}} for the action's pose bone F-curves."""
    out = {}
    for fc in action.fcurves:
        m = BONE_PATH.match(fc.data_path)
        if not m:
            continue
        out.setdefault(_unescape(m.group(1)), {}).setdefault(m.group(2), {})[fc.array_index] = fc
    return out


def bvh_names(bones):
    """BVH-safe, unique joint names: whitespace, braces and quotes become `_`."""
    used = set()
    names = {}
    for bone in bones:
        base = re.sub(r'[\s{}"]', "_", bone.name) or "bone"
        name, n = base, 1
        while name in used:
            n += 1
            name = f"{base}_{n}"
        used.add(name)
        names[bone.name] = name
    return names


def depth_first(armature):
    roots = [b for b in armature.bones if b.parent is None]
    if not roots:
        raise ConventionError(f"{armature.name} has no bones")
    if len(roots) > 1:
        names = ", ".join(b.name for b in roots[:6])
        raise ConventionError(
            f"{armature.name} has {len(roots)} root bones ({names}); Inbetween needs one root: "
            "parent them to one bone (the hips or a root bone)"
        )
    order = []
    stack = [roots[0]]
    while stack:
        b = stack.pop()
        order.append(b)
        stack.extend(reversed(b.children))
    return order


def joints_of(obj, frame):
    """The armature's bones as joints, depth first from its one root bone."""
    order = depth_first(obj.data)
    names = bvh_names(order)
    index_of = {b.name: i for i, b in enumerate(order)}
    return [
        Joint(i, b, names[b.name], index_of[b.parent.name] if b.parent else None, frame)
        for i, b in enumerate(order)
    ]


def _fmt(v):
    return repr(float(v))


def skeleton_bvh(joints, frame):
    """The rest pose as BVH text in Inbetween's axes and metres, zero frames."""
    lines = ["HIERARCHY"]
    children = {}
    for j in joints:
        children.setdefault(j.parent, []).append(j)

    def write(j, depth):
        pad = "\t" * depth
        head = "ROOT" if j.parent is None else "JOINT"
        lines.append(f"{pad}{head} {j.name}")
        lines.append(pad + "{")
        off = frame.root_offset(j.bone) if j.parent is None else frame.offset(j.bone)
        lines.append(f"{pad}\tOFFSET {_fmt(off.x)} {_fmt(off.y)} {_fmt(off.z)}")
        if j.parent is None:
            lines.append(f"{pad}\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation")
        else:
            lines.append(f"{pad}\tCHANNELS 3 Zrotation Xrotation Yrotation")
        kids = children.get(j.index, [])
        for k in kids:
            write(k, depth + 1)
        if not kids:
            e = frame.end_site(j.bone)
            lines.append(f"{pad}\tEnd Site")
            lines.append(pad + "\t{")
            lines.append(f"{pad}\t\tOFFSET {_fmt(e.x)} {_fmt(e.y)} {_fmt(e.z)}")
            lines.append(pad + "\t}")
        lines.append(pad + "}")

    write(joints[0], 0)
    lines.append("MOTION")
    lines.append("Frames: 0")
    lines.append(f"Frame Time: {1.0 / 30.0:.10f}")
    return "\n".join(lines) + "\n"


def _frame_of(x, warn):
    f = round(x)
    if abs(x - f) > 1e-3:
        warn(f)
    return int(f)


def build_request(context, obj, selected_only):
    """Reads `obj`'s active action: the skeleton, the keys and the frames to fill.

    `selected_only`: fill from the first to the last selected key (of the bones' rotation and
    root location curves) instead of the whole action.
    """
    if obj is None or obj.type != "ARMATURE":
        raise ConventionError("select an armature (the active object is not one)")
    anim = obj.animation_data
    action = anim.action if anim else None
    if action is None:
        raise ConventionError(f"{obj.name} has no action to fill: key some poses first")
    req = Request()
    req.obj, req.action = obj, action
    scene = context.scene
    req.frame = frame = convention.Frame(obj, scene)
    req.fps = scene.render.fps / (scene.render.fps_base or 1.0)

    req.joints = joints_of(obj, frame)
    order = [j.bone for j in req.joints]
    no_inherit = [b.name for b in order[1:] if not b.use_inherit_rotation]
    if no_inherit:
        raise ConventionError(
            f"bones that do not inherit their parent's rotation cannot be filled: {', '.join(no_inherit[:6])}"
        )

    curves = bone_curves(action)
    req.curves = curves
    subframes = set()
    selected = set()
    translated = []
    root = order[0].name
    for j in req.joints:
        pb = obj.pose.bones[j.bone.name]
        prop, _ = convention.channel_property(pb.rotation_mode)
        mine = curves.get(j.bone.name, {})
        fcs = list(mine.get(prop, {}).values())
        if j.bone.name == root:
            fcs += list(mine.get("location", {}).values())
        elif mine.get("location"):
            translated.append(j.bone.name)
        frames = set()
        for fc in fcs:
            for p in fc.keyframe_points:
                f = _frame_of(p.co.x, subframes.add)
                frames.add(f)
                if p.select_control_point:
                    selected.add(f)
        if frames:
            req.keyed[j.bone.name] = frames
        stale = [p for p in ("rotation_quaternion", "rotation_euler", "rotation_axis_angle") if p != prop and mine.get(p)]
        if stale:
            req.warnings.append(
                f"{j.bone.name}: rotation keys in {stale[0]} are ignored (the bone rotates in {pb.rotation_mode})"
            )
    if subframes:
        req.warnings.append(f"keys between frames were moved to the nearest frame ({len(subframes)} frames)")
    if translated:
        req.warnings.append(
            f"location keys of {len(translated)} bones other than the root keep Blender's own interpolation "
            f"({', '.join(translated[:4])}{'…' if len(translated) > 4 else ''})"
        )
    all_frames = sorted(set().union(*req.keyed.values())) if req.keyed else []
    if len(all_frames) < 2:
        raise ConventionError(
            f"{action.name} keys the bones of {obj.name} on {len(all_frames)} frame(s); "
            "a fill needs keys on at least two frames"
        )
    req.key_frames = all_frames
    req.start = all_frames[0]
    req.frames = all_frames[-1] - all_frames[0] + 1
    if selected_only:
        sel = sorted(selected)
        if len(sel) < 2:
            raise ConventionError(
                "select at least two keys on different frames (or fill the whole action)"
            )
        req.range = (sel[0], sel[-1])
    else:
        req.range = (all_frames[0], all_frames[-1])

    req.skeleton_bvh = skeleton_bvh(req.joints, frame)
    req.keys_json = json.dumps(keys_document(req), indent=1)
    return req


def _value(obj, curves, bone_name, prop, n, f):
    """The bone's `prop` channels at frame f: the F-curve where there is one, else the pose value."""
    have = curves.get(bone_name, {}).get(prop, {})
    current = getattr(obj.pose.bones[bone_name], prop)
    return [have[i].evaluate(f) if i in have else current[i] for i in range(n)]


def pose_at(req, joint, f):
    """(Inbetween local rotation, root position or None) of a joint at Blender frame f."""
    obj = req.obj
    pb = obj.pose.bones[joint.bone.name]
    prop, n = convention.channel_property(pb.rotation_mode)
    basis = convention.rotation_of(pb.rotation_mode, _value(obj, req.curves, joint.bone.name, prop, n, f))
    q = req.frame.to_inbetween_rotation(joint.rest_frame, basis)
    pos = None
    if joint.parent is None:
        loc = _value(obj, req.curves, joint.bone.name, "location", 3, f)
        pos = req.frame.root_position(joint.bone, loc)
    return q, pos


def keys_document(req):
    """The keyframe JSON document (a dict) for the request's keys."""
    keys = []
    for f in req.key_frames:
        held = [j for j in req.joints if f in req.keyed.get(j.bone.name, ()) or j.bone.name not in req.keyed]
        key = {"frame": f - req.start}
        rotations = {}
        for j in held:
            q, pos = pose_at(req, j, f)
            rotations[j.name] = [q.w, q.x, q.y, q.z]
            if pos is not None:
                key["root_position"] = [pos.x, pos.y, pos.z]
        if len(held) < len(req.joints):
            key["partial"] = True
        key["rotations"] = rotations
        keys.append(key)
    return {
        "fps": req.fps,
        "frames": req.frames,
        "joints": [j.name for j in req.joints],
        "keys": keys,
    }


def action_fingerprint(action):
    """Every F-curve point of `action` (path, index, frame, value, handles, interpolation): to
    check that a fill left the user's action as it was."""
    out = []
    for fc in action.fcurves:
        for p in fc.keyframe_points:
            out.append(
                (
                    fc.data_path,
                    fc.array_index,
                    tuple(p.co),
                    tuple(p.handle_left),
                    tuple(p.handle_right),
                    p.interpolation,
                )
            )
    return out

