# SPDX-License-Identifier: MIT OR Apache-2.0
"""Inbetween for Blender: fills the frames between an armature's keys with Inbetween (PC-MRL,
cubic or LERP) and keys the result on a new action. See docs/BLENDER.md in Inbetween's
repository."""

bl_info = {
    "name": "Inbetween",
    "author": "Inbetween contributors",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "Dope Sheet / Graph Editor ▸ Sidebar ▸ Inbetween; Key ▸ Fill with Inbetween",
    "description": "Fill the frames between an armature's keys with a learned in-betweener (PC-MRL), cubic or LERP",
    "category": "Animation",
}

import os
import subprocess
import tempfile

import bpy
from bpy.props import BoolProperty, EnumProperty, PointerProperty, StringProperty
from bpy.types import AddonPreferences, Operator, Panel, PropertyGroup

from . import apply, bvh, keys, runner
from . import convention
from .convention import ConventionError

METHOD_ITEMS = [
    ("PCMRL", "PC-MRL", "The learned in-betweener, with the model `inbetween models` lists for this skeleton"),
    ("CUBIC", "Cubic", "A C1 spline through the keys"),
    ("LERP", "LERP", "Linear positions, spherical-linear rotations"),
]
RANGE_ITEMS = [
    ("ACTION", "Whole Action", "Fill every frame from the action's first key to its last"),
    ("SELECTED", "Between Selected Keys", "Fill from the first selected key to the last selected key"),
]


def prefs(context):
    addon = context.preferences.addons.get(__package__)
    return addon.preferences if addon else None


def binary(context):
    p = prefs(context)
    return runner.find_binary(p.binary_path if p else "")


class InbetweenPreferences(AddonPreferences):
    bl_idname = __package__

    binary_path: StringProperty(
        name="Inbetween Program",
        description="The `inbetween` executable; empty: the one on PATH",
        subtype="FILE_PATH",
        default="",
    )
    keep_files: BoolProperty(
        name="Keep Exchange Files",
        description="Keep the skeleton, keys and filled BVH of each fill in the system's temporary folder (for bug reports)",
        default=False,
    )

    def draw(self, context):
        col = self.layout.column()
        col.prop(self, "binary_path")
        try:
            col.label(text=f"Using {binary(context)}", icon="CHECKMARK")
        except runner.RunError as e:
            col.label(text=str(e), icon="ERROR")
        col.prop(self, "keep_files")


class InbetweenSettings(PropertyGroup):
    method: EnumProperty(name="Method", items=METHOD_ITEMS, default="PCMRL")
    contacts: BoolProperty(
        name="Contacts",
        description="After the fill, keep feet that are low and slow planted (`--contacts auto`)",
        default=True,
    )
    frame_range: EnumProperty(name="Frames", items=RANGE_ITEMS, default="ACTION")
    model_status: StringProperty(name="Model", default="")
    model_found: EnumProperty(
        items=[("UNKNOWN", "Unknown", ""), ("FOUND", "Found", ""), ("NONE", "None", "")],
        default="UNKNOWN",
    )
    model_for: StringProperty(default="")


# Fills running in this Blender (their scratch folders): not saved with the file.
RUNNING = set()


def _sentence(text):
    """A message for the status bar: its first letter a capital."""
    return text[:1].upper() + text[1:]


def _redraw_panels(context):
    for window in context.window_manager.windows:
        for area in window.screen.areas:
            if area.type in ("DOPESHEET_EDITOR", "GRAPH_EDITOR"):
                for region in area.regions:
                    if region.type == "UI":
                        region.tag_redraw()


def _active_armature(context):
    obj = context.active_object
    return obj if obj is not None and obj.type == "ARMATURE" else None


class INBETWEEN_OT_fill(Operator):
    """Fill the frames between the active armature's keys with Inbetween, onto a new action"""

    bl_idname = "inbetween.fill"
    bl_label = "Fill with Inbetween"
    bl_options = {"REGISTER", "UNDO"}

    # Not remembered between calls (SKIP_SAVE): what is not given comes from the panel.
    method: EnumProperty(name="Method", items=METHOD_ITEMS, default="PCMRL", options={"SKIP_SAVE"})
    contacts: BoolProperty(
        name="Contacts", description="Keep low, slow feet planted after the fill", default=True, options={"SKIP_SAVE"}
    )
    frame_range: EnumProperty(name="Frames", items=RANGE_ITEMS, default="ACTION", options={"SKIP_SAVE"})

    _job = None
    _timer = None
    _sent = None
    _what = ""
    _key = ""
    _shown = ""

    @classmethod
    def poll(cls, context):
        obj = _active_armature(context)
        if obj is None:
            cls.poll_message_set("Select an armature")
            return False
        if not (obj.animation_data and obj.animation_data.action):
            cls.poll_message_set("The armature has no action")
            return False
        return True

    def _settings_from_scene(self, context):
        s = context.scene.inbetween
        for name in ("method", "contacts", "frame_range"):
            if not self.properties.is_property_set(name):
                setattr(self, name, getattr(s, name))

    def _request(self, context):
        return keys.build_request(context, _active_armature(context), self.frame_range == "SELECTED")

    def _start(self, context):
        req = self._request(context)
        for w in req.warnings:
            self.report({"WARNING"}, w)
        p = prefs(context)
        self._job = runner.Job(binary(context), req, self.method, self.contacts, keep_files=bool(p and p.keep_files))
        self._sent = (req.obj.name, req.action.name, req.keys_json, req.skeleton_bvh, req.range)
        return req

    def _finish(self, context):
        """Reads the answer and keys it; the job's files are removed either way."""
        job = self._job
        self._job = None
        try:
            if job.returncode != 0:
                raise runner.RunError(runner.explain(job.stderr(), self.method))
            name, action_name, sent_keys, sent_skeleton, sent_range = self._sent
            obj = bpy.data.objects.get(name)
            if obj is None or not (obj.animation_data and obj.animation_data.action) or obj.animation_data.action.name != action_name:
                raise runner.RunError(f"{name} or its action {action_name} changed while Inbetween was filling: fill again")
            # The keys and rig as they are now must be those sent; the range is the one chosen at
            # the start, whatever is selected now.
            req = keys.build_request(context, obj, False)
            if req.keys_json != sent_keys or req.skeleton_bvh != sent_skeleton:
                raise runner.RunError("the keys or the rig changed while Inbetween was filling: fill again")
            req.range = sent_range
            motion = bvh.read(job.output)
            new = apply.write_back(req, motion)
        finally:
            job.cleanup()
        a, b = req.range
        method = dict((k, n) for k, n, _ in METHOD_ITEMS)[self.method]
        self.report(
            {"INFO"},
            f"Inbetween: frames {a}–{b} filled by {method}{' + contacts' if self.contacts else ''} in "
            f"{job.elapsed():.1f} s onto the action “{new.name}” (“{req.action.name}” is kept)",
        )
        return new

    def execute(self, context):
        # Scripts (and Adjust Last Operation) run the fill to the end before returning.
        self._settings_from_scene(context)
        try:
            self._start(context)
            self._job.wait()
            self._finish(context)
        except (ConventionError, runner.RunError, bvh.BvhError, RuntimeError) as e:
            if self._job is not None:
                self._job.cancel()
                self._job = None
            self.report({"ERROR"}, _sentence(str(e)))
            return {"CANCELLED"}
        return {"FINISHED"}

    def invoke(self, context, event):
        self._settings_from_scene(context)
        try:
            req = self._start(context)
        except (ConventionError, runner.RunError) as e:
            self.report({"ERROR"}, _sentence(str(e)))
            return {"CANCELLED"}
        wm = context.window_manager
        self._timer = wm.event_timer_add(0.1, window=context.window)
        wm.modal_handler_add(self)
        self._key = self._job.dir
        RUNNING.add(self._key)
        self._what = f"frames {req.range[0]}–{req.range[1]}"
        self._status(context, self._what)
        return {"RUNNING_MODAL"}

    def _status(self, context, what):
        method = dict((k, n) for k, n, _ in METHOD_ITEMS)[self.method]
        text = f"Inbetween: filling {what} with {method}… {int(self._job.elapsed())} s (Esc cancels)"
        # Redraw only when the words change: a software-rendered UI redraws slowly.
        if text != self._shown and context.workspace:
            context.workspace.status_text_set(text)
        if not self._shown:
            _redraw_panels(context)
        self._shown = text

    def _end_modal(self, context):
        context.window_manager.event_timer_remove(self._timer)
        self._timer = None
        RUNNING.discard(self._key)
        if context.workspace:
            context.workspace.status_text_set(None)
        _redraw_panels(context)

    def modal(self, context, event):
        try:
            if event.type == "ESC" and event.value == "PRESS":
                self._job.cancel()
                self._job = None
                self._end_modal(context)
                self.report({"WARNING"}, "Inbetween: fill cancelled; nothing was changed")
                return {"CANCELLED"}
            if event.type != "TIMER":
                return {"PASS_THROUGH"}
            if self._job.poll() is None:
                self._status(context, self._what)
                return {"PASS_THROUGH"}
            self._end_modal(context)
            self._finish(context)
        except (ConventionError, runner.RunError, bvh.BvhError, RuntimeError) as e:
            self._abort(context)
            self.report({"ERROR"}, _sentence(str(e)))
            return {"CANCELLED"}
        except Exception as e:
            # Whatever went wrong, the child, the timer and the status bar do not outlive it.
            self._abort(context)
            self.report({"ERROR"}, f"Inbetween: {type(e).__name__}: {e}")
            raise
        return {"FINISHED"}

    def _abort(self, context):
        if self._job is not None:
            self._job.cancel()
            self._job = None
        if self._timer is not None:
            self._end_modal(context)

    def cancel(self, context):
        # Blender ends a running modal operator (a file load, quitting): the child goes too.
        self._abort(context)


class INBETWEEN_OT_find_model(Operator):
    """Look up a learned model for the active armature's skeleton, as `inbetween interpolate --method pcmrl` does"""

    bl_idname = "inbetween.find_model"
    bl_label = "Find Model"
    bl_options = {"REGISTER"}

    @classmethod
    def poll(cls, context):
        return _active_armature(context) is not None

    def execute(self, context):
        obj = _active_armature(context)
        s = context.scene.inbetween
        try:
            frame = convention.Frame(obj, context.scene)
            joints = keys.joints_of(obj, frame)
            found, message = runner.find_model(binary(context), keys.skeleton_bvh(joints, frame))
        except (ConventionError, runner.RunError) as e:
            s.model_found, s.model_status, s.model_for = "NONE", str(e), obj.name
            self.report({"ERROR"}, _sentence(str(e)))
            return {"CANCELLED"}
        s.model_found = "FOUND" if found else "NONE"
        s.model_status = message
        s.model_for = obj.name
        self.report({"INFO"} if found else {"WARNING"}, f"{obj.name}: {message}")
        return {"FINISHED"}


# The editor's import keys a clip every 10 frames; the bundled character comes in so too.
KEY_EVERY = 10


def _import_bvh(path):
    """Blender's BVH importer; where it runs on Python 3.11 or newer (Debian's Blender 3.4), its
    `open(path, 'rU')` is refused, so its module gets an `open` without the `U` for the call."""
    import builtins

    import addon_utils

    addon_utils.enable("io_anim_bvh")
    import io_anim_bvh.import_bvh as importer

    def open_without_u(file, mode="r", *args, **kwargs):
        return builtins.open(file, mode.replace("U", ""), *args, **kwargs)

    had = "open" in vars(importer)
    saved = vars(importer).get("open")
    importer.open = open_without_u
    try:
        bpy.ops.import_anim.bvh(filepath=path, update_scene_fps=True, update_scene_duration=True)
    finally:
        if had:
            importer.open = saved
        else:
            del importer.open


def _keep_every(action, every):
    """Deletes every key but those on every `every`-th frame from the first, and the last."""
    first, last = (round(v) for v in action.frame_range)
    for fc in action.fcurves:
        kp = fc.keyframe_points
        for p in reversed(list(kp)):
            f = round(p.co.x)
            if (f - first) % every != 0 and f != last:
                kp.remove(p, fast=True)
        fc.update()


class INBETWEEN_OT_add_bundled_character(Operator):
    """Add Inbetween's bundled humanoid (21 joints) with its demo motion: its learned model is built into the program"""

    bl_idname = "inbetween.add_bundled_character"
    bl_label = "Add Bundled Character"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        folder = tempfile.mkdtemp(prefix="inbetween-blender-character-")
        path = os.path.join(folder, "Inbetween_character.bvh")
        try:
            rc, _, err = runner.run_quick([binary(context), "convert", "default", path])
            if rc != 0:
                raise runner.RunError(runner.explain(err, "CUBIC"))
            _import_bvh(path)
        except (runner.RunError, RuntimeError) as e:
            self.report({"ERROR"}, _sentence(str(e)))
            return {"CANCELLED"}
        finally:
            try:
                os.remove(path)
                os.rmdir(folder)
            except OSError:
                pass
        obj = context.active_object
        if obj is not None and obj.type == "ARMATURE":
            obj.name = "Inbetween character"
            if obj.animation_data and obj.animation_data.action:
                obj.animation_data.action.name = "Inbetween character wave"
                _keep_every(obj.animation_data.action, KEY_EVERY)
        self.report(
            {"INFO"},
            f"Added Inbetween's bundled character, its wave keyed every {KEY_EVERY} frames: PC-MRL fills it with the built-in model",
        )
        return {"FINISHED"}


class INBETWEEN_OT_open_editor(Operator):
    """Open the active armature's skeleton in Inbetween's editor, where Model ▸ Adapt to this character… trains a model for it"""

    bl_idname = "inbetween.open_editor"
    bl_label = "Open in Inbetween"
    bl_options = {"REGISTER"}

    @classmethod
    def poll(cls, context):
        return _active_armature(context) is not None

    def execute(self, context):
        obj = _active_armature(context)
        try:
            frame = convention.Frame(obj, context.scene)
            joints = keys.joints_of(obj, frame)
            program = binary(context)
        except (ConventionError, runner.RunError) as e:
            self.report({"ERROR"}, _sentence(str(e)))
            return {"CANCELLED"}
        folder = os.path.join(tempfile.gettempdir(), "inbetween-blender")
        os.makedirs(folder, exist_ok=True)
        safe = "".join(c if c.isalnum() or c in "-_" else "_" for c in obj.name) or "armature"
        path = os.path.join(folder, f"{safe}.bvh")
        with open(path, "w", encoding="utf-8") as f:
            f.write(keys.skeleton_bvh(joints, frame))
        try:
            subprocess.Popen(
                [program, "edit", path],
                stdin=subprocess.DEVNULL,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
                start_new_session=True,
            )
        except OSError as e:
            self.report({"ERROR"}, f"could not start {program}: {e}")
            return {"CANCELLED"}
        self.report(
            {"INFO"},
            f"Opened {obj.name} in Inbetween: Model ▸ Adapt to this character… trains its model; then Find Model here",
        )
        return {"FINISHED"}


def draw_fill(layout, context):
    s = context.scene.inbetween
    obj = _active_armature(context)
    col = layout.column()
    if obj is None:
        col.label(text="Select an armature", icon="INFO")
    else:
        col.label(text=obj.name, icon="ARMATURE_DATA")
        if obj.animation_data and obj.animation_data.action:
            col.label(text=obj.animation_data.action.name, icon="ACTION")
        else:
            col.label(text="No action to fill", icon="INFO")
    col.row().prop(s, "method", expand=True)
    col.prop(s, "contacts")
    col.prop(s, "frame_range", text="")
    if s.method == "PCMRL" and obj is not None:
        box = col.box()
        if s.model_for == obj.name and s.model_status:
            box.label(text=s.model_status, icon="CHECKMARK" if s.model_found == "FOUND" else "ERROR")
            if s.model_found == "NONE":
                box.operator(INBETWEEN_OT_add_bundled_character.bl_idname, icon="OUTLINER_OB_ARMATURE")
                box.operator(INBETWEEN_OT_open_editor.bl_idname, icon="WINDOW")
        box.operator(INBETWEEN_OT_find_model.bl_idname, icon="VIEWZOOM")
    row = col.row()
    row.scale_y = 1.4
    row.enabled = not RUNNING
    row.operator(INBETWEEN_OT_fill.bl_idname, text="Filling…" if RUNNING else "Fill with Inbetween", icon="IPO_BEZIER")


class _FillPanel:
    bl_region_type = "UI"
    bl_category = "Inbetween"
    bl_label = "Fill with Inbetween"

    @classmethod
    def poll(cls, context):
        # Not in the Timeline, which is a Dope Sheet too.
        return getattr(context.space_data, "mode", "") != "TIMELINE"

    def draw(self, context):
        draw_fill(self.layout, context)


class INBETWEEN_PT_dopesheet(_FillPanel, Panel):
    bl_space_type = "DOPESHEET_EDITOR"
    bl_idname = "INBETWEEN_PT_dopesheet"


class INBETWEEN_PT_graph(_FillPanel, Panel):
    bl_space_type = "GRAPH_EDITOR"
    bl_idname = "INBETWEEN_PT_graph"


def menu_entry(self, context):
    self.layout.separator()
    self.layout.operator(INBETWEEN_OT_fill.bl_idname, icon="IPO_BEZIER")


CLASSES = (
    InbetweenPreferences,
    InbetweenSettings,
    INBETWEEN_OT_fill,
    INBETWEEN_OT_find_model,
    INBETWEEN_OT_add_bundled_character,
    INBETWEEN_OT_open_editor,
    INBETWEEN_PT_dopesheet,
    INBETWEEN_PT_graph,
)


def register():
    for cls in CLASSES:
        bpy.utils.register_class(cls)
    bpy.types.Scene.inbetween = PointerProperty(type=InbetweenSettings)
    bpy.types.DOPESHEET_MT_key.append(menu_entry)
    bpy.types.GRAPH_MT_key.append(menu_entry)


def unregister():
    bpy.types.GRAPH_MT_key.remove(menu_entry)
    bpy.types.DOPESHEET_MT_key.remove(menu_entry)
    del bpy.types.Scene.inbetween
    for cls in reversed(CLASSES):
        bpy.utils.unregister_class(cls)
