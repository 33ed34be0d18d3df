# SPDX-License-Identifier: MIT OR Apache-2.0
"""Reads the BVH that `inbetween interpolate` writes: per joint, its local rotation in every
frame (a `Quaternion` in Inbetween's axes) and the root's position. Euler channels apply in the
order listed (`Zrotation Xrotation Yrotation` is Rz · Rx · Ry), angles in degrees."""

import math

from mathutils import Euler, Quaternion, Vector

AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}


class BvhError(Exception):
    pass


class Motion:
    def __init__(self):
        self.names = []  # joint names in file order
        self.channels = []  # per joint: list of channel names
        self.frames = 0
        self.frame_time = 0.0
        self.rotations = {}  # name -> [Quaternion per frame]
        self.root_positions = []  # [Vector per frame], metres as written


def read(path, metres_per_unit=1.0):
    with open(path, encoding="utf-8") as f:
        text = f.read()
    head, sep, motion = text.partition("MOTION")
    if not sep:
        raise BvhError(f"{path}: no MOTION section")
    m = Motion()
    tokens = head.split()
    i = 0
    while i < len(tokens):
        t = tokens[i]
        if t in ("ROOT", "JOINT"):
            m.names.append(tokens[i + 1])
            m.channels.append([])
            i += 2
        elif t == "CHANNELS":
            n = int(tokens[i + 1])
            m.channels[-1] = tokens[i + 2 : i + 2 + n]
            i += 2 + n
        else:
            i += 1
    lines = [ln for ln in motion.splitlines() if ln.strip()]
    try:
        m.frames = int(lines[0].split(":")[1])
        m.frame_time = float(lines[1].split(":")[1])
    except (IndexError, ValueError) as e:
        raise BvhError(f"{path}: bad MOTION header") from e
    rows = lines[2 : 2 + m.frames]
    if len(rows) != m.frames:
        raise BvhError(f"{path}: {m.frames} frames announced, {len(rows)} found")
    # Per joint: where its values start, its position channels (value index, axis), and its
    # rotation as one Euler (three distinct axes: Blender's order is the file's reversed, as
    # Blender's `XYZ` turns about X first) or as a product of single turns.
    plans = []
    start = 0
    for chans in m.channels:
        pos = [(start + i, "XYZ".index(c[0].upper())) for i, c in enumerate(chans) if c.lower().endswith("position")]
        rot = [(start + i, c[0].upper()) for i, c in enumerate(chans) if c.lower().endswith("rotation")]
        order = "".join(a for _, a in rot)
        euler = order[::-1] if len(rot) == 3 and len(set(order)) == 3 else None
        plans.append((pos, rot, euler))
        start += len(chans)
    for name in m.names:
        m.rotations[name] = []
    for row in rows:
        values = [float(v) for v in row.split()]
        if len(values) != start:
            raise BvhError(f"{path}: a frame has {len(values)} values, the channels want {start}")
        for j, name in enumerate(m.names):
            pos, rot, euler = plans[j]
            if euler:
                angles = {a: math.radians(values[i]) for i, a in rot}
                q = Euler((angles["X"], angles["Y"], angles["Z"]), euler).to_quaternion()
            else:
                q = Quaternion()
                for i, a in rot:
                    q = q @ Quaternion(AXES[a], math.radians(values[i]))
            m.rotations[name].append(q)
            if j == 0:
                p = [0.0, 0.0, 0.0]
                for i, axis in pos:
                    p[axis] = values[i] * metres_per_unit
                m.root_positions.append(Vector(p))
    return m
