# SPDX-License-Identifier: MIT OR Apache-2.0
"""Reads the BVH that `inbetween interpolate` writes: per joint, its local rotation in every
frame (a `Quaternion` in Inbetween's axes) and the root's position. Euler channels apply in the
order listed (`Zrotation Xrotation Yrotation` is Rz · Rx · Ry), angles in degrees."""

import math

from mathutils import Quaternion, Vector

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
    for name in m.names:
        m.rotations[name] = []
    for row in rows:
        values = [float(v) for v in row.split()]
        k = 0
        for j, name in enumerate(m.names):
            q = Quaternion()
            pos = [0.0, 0.0, 0.0]
            for ch in m.channels[j]:
                v = values[k]
                k += 1
                axis = ch[0].upper()
                if ch.lower().endswith("rotation"):
                    q = q @ Quaternion(AXES[axis], math.radians(v))
                else:
                    pos["XYZ".index(axis)] = v * metres_per_unit
            m.rotations[name].append(q)
            if j == 0:
                m.root_positions.append(Vector(pos))
        if k != len(values):
            raise BvhError(f"{path}: a frame has {len(values)} values, the channels want {k}")
    return m
