# SPDX-License-Identifier: MIT OR Apache-2.0
"""The one place where Blender's conventions meet Inbetween's.

Inbetween (docs/KEYS.md, README "Formats"): right-handed, **Y up**, the character facing **+Z**
with its left on +X, **metres**; every joint's rest rotation is the identity, so a joint's
offset is its head relative to its parent's head in world axes at rest, and a key's rotations
are **local** to the parent joint, quaternions written `[w, x, y, z]`; the root's position is
its world position.

Blender: **Z up**, a character facing **-Y** with its left on +X (Front view looks along +Y),
lengths in scene units (`unit_settings.scale_length` metres each) times the armature object's
scale. A bone has a rest orientation of its own (its Y axis along the bone, turned by its roll):
`bone.matrix_local` in armature space. A pose bone's rotation (quaternion, Euler or axis-angle)
is relative to that rest, in the bone's own axes.

The mapping, with
    C    = the turn from Blender's world axes to Inbetween's: (x, y, z) -> (x, z, -y), a -90° turn
           about X (so -Y, Blender's front, becomes +Z, and Z up becomes Y up),
    W, s = the armature object's world rotation and its (uniform) scale,
    u    = the scene's metres per unit,
    R_j  = bone j's rest rotation in armature space (`bone.matrix_local`, rotation part),
    A_j  = C · W · R_j,
    B_j  = the pose bone's rotation (the basis rotation the F-curves key),
is, for every bone, root or not (the parent's rest cancels out):

    Inbetween's local rotation   q_j = A_j · B_j · A_j⁻¹        (and back: B_j = A_j⁻¹ · q_j · A_j)
    offset of joint j            o_j = u · C · (M · head_j)              for the root
                                 o_j = u · s · C · W · (head_j − head_parent)   otherwise
    root position                p   = u · C · (M · head_root(pose))
    End Site of a leaf bone      e_j = u · s · C · W · (tail_j − head_j)

where M is the object's world matrix and heads and tails are the rest ones in armature space.
A parentless root bone's posed head is `matrix_local @ location` (in armature axes,
`head + location`, when the bone's Local Location is off).

What does not map: translation of bones other than the root (Inbetween moves only its root), bone
scale, a non-uniform or sheared object transform, bones that do not inherit their parent's
rotation. The caller refuses or leaves them as they are.
"""

import math

from mathutils import Euler, Matrix, Quaternion, Vector

# Blender world axes -> Inbetween's: a -90° turn about X.
C = Quaternion((1.0, 0.0, 0.0), -math.pi / 2.0)
C_INV = C.inverted()


class ConventionError(Exception):
    """The armature has something the conventions cannot carry over; the message says what."""


class Frame:
    """The conversion for one armature object: its world matrix, scale and the scene's units."""

    def __init__(self, obj, scene):
        mw = obj.matrix_world.copy()
        loc, rot, scale = mw.decompose()
        sx, sy, sz = scale
        if min(sx, sy, sz) <= 0.0:
            raise ConventionError(
                f"{obj.name} has a zero or negative scale {tuple(round(v, 4) for v in scale)}; "
                "Inbetween needs a positive, uniform scale"
            )
        if max(sx, sy, sz) > 1.0001 * min(sx, sy, sz):
            raise ConventionError(
                f"{obj.name} has a non-uniform scale {tuple(round(v, 4) for v in scale)}: "
                "apply it (Object ▸ Apply ▸ Scale) or make it uniform first"
            )
        # Shear shows as a matrix that loc/rot/scale do not rebuild.
        rebuilt = Matrix.LocRotScale(loc, rot, scale)
        if max(abs(a - b) for ra, rb in zip(rebuilt, mw) for a, b in zip(ra, rb)) > 1e-4 * max(1.0, sx):
            raise ConventionError(f"{obj.name}'s transform is sheared; Inbetween needs rotation, uniform scale and location")
        self.matrix_world = mw
        self.matrix_world_inv = mw.inverted()
        self.world_rot = rot.normalized()
        self.scale = (sx + sy + sz) / 3.0
        self.metres_per_unit = scene.unit_settings.scale_length or 1.0

    # -- rest -----------------------------------------------------------------------------

    def rest_frame(self, bone):
        """A_j = C · W · R_j for a `bpy.types.Bone`."""
        return C @ self.world_rot @ bone.matrix_local.to_quaternion()

    def root_offset(self, bone):
        return self.metres_per_unit * (C @ (self.matrix_world @ bone.head_local))

    def offset(self, bone):
        d = bone.head_local - bone.parent.head_local
        return self.metres_per_unit * self.scale * (C @ (self.world_rot @ d))

    def end_site(self, bone):
        d = bone.tail_local - bone.head_local
        return self.metres_per_unit * self.scale * (C @ (self.world_rot @ d))

    # -- pose -----------------------------------------------------------------------------

    @staticmethod
    def to_inbetween_rotation(rest_frame, basis):
        """q_j = A_j · B_j · A_j⁻¹ (both `Quaternion`s)."""
        return (rest_frame @ basis @ rest_frame.inverted()).normalized()

    @staticmethod
    def to_blender_rotation(rest_frame, q):
        """B_j = A_j⁻¹ · q_j · A_j."""
        return (rest_frame.inverted() @ q @ rest_frame).normalized()

    def root_position(self, bone, location):
        """Inbetween's root position for a parentless bone posed at `location`."""
        if bone.use_local_location:
            head = bone.matrix_local @ Vector(location)
        else:
            head = bone.head_local + Vector(location)
        return self.metres_per_unit * (C @ (self.matrix_world @ head))

    def root_location(self, bone, position):
        """The pose bone `location` that puts a parentless root at Inbetween's `position`."""
        head = self.matrix_world_inv @ (C_INV @ (Vector(position) / self.metres_per_unit))
        if bone.use_local_location:
            return bone.matrix_local.inverted() @ head
        return head - bone.head_local


def rotation_of(mode, values):
    """A pose bone's rotation as a `Quaternion` from its channel values in `mode`."""
    if mode == "QUATERNION":
        q = Quaternion(values[:4])
        if q.magnitude < 1e-12:
            return Quaternion()
        return q.normalized()
    if mode == "AXIS_ANGLE":
        angle, x, y, z = values[:4]
        axis = Vector((x, y, z))
        if axis.length < 1e-12:
            return Quaternion()
        return Quaternion(axis.normalized(), angle)
    return Euler(values[:3], mode).to_quaternion()


def channels_of(mode, q, previous):
    """The channel values of rotation `q` in `mode`, continuous with `previous` (the values one
    frame before, or None): the quaternion hemisphere kept, Euler angles unwrapped."""
    if mode == "QUATERNION":
        if previous is not None and sum(a * b for a, b in zip(q, previous)) < 0.0:
            q = -q
        return tuple(q)
    if mode == "AXIS_ANGLE":
        axis, angle = q.to_axis_angle()
        if previous is not None:
            prev_axis = Vector(previous[1:4])
            if prev_axis.dot(axis) < 0.0:
                axis, angle = -axis, -angle
        return (angle, axis.x, axis.y, axis.z)
    if previous is not None:
        return tuple(q.to_euler(mode, Euler(previous[:3], mode)))
    return tuple(q.to_euler(mode))


def channel_property(mode):
    """The pose bone property (F-curve data path ending) and its number of channels."""
    if mode == "QUATERNION":
        return "rotation_quaternion", 4
    if mode == "AXIS_ANGLE":
        return "rotation_axis_angle", 4
    return "rotation_euler", 3
