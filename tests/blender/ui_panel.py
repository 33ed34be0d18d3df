# SPDX-License-Identifier: MIT OR Apache-2.0
"""The add-on in Blender's own window: the panel drawn in the Dope Sheet, and the fill run as the
panel's button runs it (the modal operator polling the child process, the UI free meanwhile).
Needs a display (Xvfb); `tests/blender/screenshot.sh` runs it:

    INBETWEEN_BIN=… INBETWEEN_ADDON_DIR=blender INBETWEEN_SHOT=screenshots/blender_panel.png \
    blender --factory-startup -p 0 0 1280 800 --python tests/blender/ui_panel.py

Writes the screenshot (ImageMagick's `import -window root`) 1.6 s into the fill, the program
made to take INBETWEEN_SLOW seconds (default 4) by a wrapper that sleeps first; exits 0 when the
modal fill made a new action, Blender's timers kept running meanwhile (no gap over half of
that) and one undo took the fill back; 1 otherwise.
"""

import os
import math
import stat
import subprocess
import sys
import tempfile
import time
import traceback

import addon_utils
import bpy
from mathutils import Euler

BIN = os.environ["INBETWEEN_BIN"]
# Seconds the program is made to take (a wrapper that sleeps first), so that the check can count
# how often Blender's UI ran meanwhile.
SLOW = float(os.environ.get("INBETWEEN_SLOW", "4"))
ADDON_DIR = os.path.abspath(os.environ.get("INBETWEEN_ADDON_DIR", "blender"))
SHOT = os.environ.get("INBETWEEN_SHOT", "")
STATE = {"step": 0, "started": time.monotonic(), "fill_started": 0.0, "ticks": 0}


def log(*args):
    print(f"[ui {time.monotonic() - STATE['started']:5.1f} s]", *args, flush=True)


def finish(code):
    log("exit", code)
    sys.stdout.flush()
    os._exit(code)


def dopesheet():
    """The largest Dope Sheet of the window (the one the panel is shown in)."""
    win = bpy.context.window_manager.windows[0]
    areas = [a for a in win.screen.areas if a.type == "DOPESHEET_EDITOR"]
    if not areas:
        raise RuntimeError("no Dope Sheet in the window")
    return win, max(areas, key=lambda a: a.width * a.height)


def region(area, kind):
    return next(r for r in area.regions if r.type == kind)


def step():
    try:
        return _step()
    except Exception:
        traceback.print_exc()
        finish(1)


def _step():
    s = STATE
    win = bpy.context.window_manager.windows[0]
    if s["step"] == 0:
        sys.path.insert(0, ADDON_DIR)
        # The Dope Sheet's sidebar opens on its first tab; without the Pose Library's, that is ours.
        addon_utils.disable("pose_library", default_set=True)
        addon_utils.enable("inbetween", default_set=True, handle_error=None)
        program = BIN
        if SLOW > 0:
            program = os.path.join(tempfile.mkdtemp(prefix="inbetween-ui-"), "slow-inbetween")
            with open(program, "w") as f:
                f.write(f'#!/bin/sh\nsleep {SLOW}\nexec "{BIN}" "$@"\n')
            os.chmod(program, os.stat(program).st_mode | stat.S_IXUSR)
        bpy.context.preferences.addons["inbetween"].preferences.binary_path = program
        with bpy.context.temp_override(window=win):
            for obj in list(bpy.data.objects):
                bpy.data.objects.remove(obj)
            bpy.ops.inbetween.add_bundled_character()
            win.workspace = bpy.data.workspaces["Animation"]
        s["step"] = 1
        return 1.0
    if s["step"] == 1:
        # The Animation workspace: its middle 3D view becomes the Dope Sheet with the panel, the
        # left one (a camera view) shows the character from the front, the bottom one a timeline.
        screen = win.screen
        views = sorted((a for a in screen.areas if a.type == "VIEW_3D"), key=lambda a: a.width * a.height)
        big = views[-1]
        big.type = "DOPESHEET_EDITOR"
        for a in screen.areas:
            if a.type == "DOPESHEET_EDITOR" and a != big and a.spaces.active.mode != "TIMELINE":
                # The bottom Dope Sheet shows the curves instead.
                a.type = "GRAPH_EDITOR"
                a.spaces.active.show_region_ui = False
                a.spaces.active.dopesheet.show_only_selected = False
        space = big.spaces.active
        space.show_region_ui = True
        space.dopesheet.show_only_selected = False
        obj = bpy.data.objects["Inbetween character"]
        bpy.context.view_layer.objects.active = obj
        obj.select_set(True)
        scene = bpy.context.scene
        scene.frame_start, scene.frame_end = (round(v) for v in obj.animation_data.action.frame_range)
        scene.frame_set(26)
        with bpy.context.temp_override(window=win, area=big, region=region(big, "WINDOW")):
            bpy.ops.inbetween.find_model()
        s["step"] = 2
        return 1.0
    if s["step"] == 2:
        win, area = dopesheet()
        with bpy.context.temp_override(window=win, area=area, region=region(area, "WINDOW")):
            bpy.ops.action.view_all()
        for a in win.screen.areas:
            if a.type == "GRAPH_EDITOR":
                with bpy.context.temp_override(window=win, area=a, region=region(a, "WINDOW")):
                    bpy.ops.graph.view_all()
        for a in win.screen.areas:
            if a.type == "VIEW_3D":
                # From the front and a little to the side, the character's 1.5 m filling the view.
                r3d = a.spaces.active.region_3d
                r3d.view_perspective = "PERSP"
                r3d.view_rotation = Euler((math.radians(80), 0.0, math.radians(25))).to_quaternion()
                r3d.view_location = (0.0, 0.0, 0.8)
                r3d.view_distance = 3.2
                a.tag_redraw()
                # Bones are drawn as overlays, which this workspace's left view has off.
                a.spaces.active.overlay.show_overlays = True
        area.tag_redraw()
        s["step"] = 3
        return 1.5
    if s["step"] == 3:
        win, area = dopesheet()
        obj = bpy.data.objects["Inbetween character"]
        s["before"] = obj.animation_data.action.name
        with bpy.context.temp_override(window=win, area=area, region=region(area, "WINDOW")):
            result = bpy.ops.inbetween.fill("INVOKE_DEFAULT")
        log("invoke:", result)
        if result != {"RUNNING_MODAL"}:
            finish(1)
        s["fill_started"] = time.monotonic()
        s["step"] = 4
        return 0.05
    if s["step"] == 4:
        now = time.monotonic()
        s["ticks"] += 1
        s["gap"] = max(s.get("gap", 0.0), now - s.get("last", s["fill_started"]))
        s["last"] = now
        import inbetween

        # The picture: the panel and the status bar's progress, 1.6 s into the fill.
        if SHOT and "shot" not in s and now - s["fill_started"] > min(1.6, SLOW / 2):
            os.makedirs(os.path.dirname(os.path.abspath(SHOT)), exist_ok=True)
            s["shot"] = subprocess.Popen(["import", "-window", "root", SHOT])
        if inbetween.RUNNING:
            if time.monotonic() - s["fill_started"] > 120:
                log("the fill did not finish in 120 s")
                finish(1)
            return 0.05
        obj = bpy.data.objects["Inbetween character"]
        after = obj.animation_data.action.name
        took = time.monotonic() - s["fill_started"]
        log(f"modal fill done in {took:.2f} s, the UI ran {s['ticks']} timer ticks meanwhile: {s['before']} -> {after}")
        ok = after != s["before"] and after.endswith(".inbetween") and s["before"] in bpy.data.actions
        # A timer every 0.05 s: a UI blocked while the program ran would see one long gap.
        log(f"longest gap between timer ticks: {s['gap']:.2f} s")
        if SLOW > 0 and s["gap"] > SLOW / 2:
            log("the UI was blocked while the program ran")
            ok = False
        if "shot" in s:
            ok = s["shot"].wait() == 0 and ok
            log("screenshot", SHOT)
        if not ok:
            finish(1)
        s["after"] = after
        s["step"] = 5
        return 0.5
    if s["step"] == 5:
        # One undo step takes the whole fill back: the user's action again, the new one gone.
        win, area = dopesheet()
        with bpy.context.temp_override(window=win, area=area, region=region(area, "WINDOW")):
            bpy.ops.ed.undo()
        obj = bpy.data.objects["Inbetween character"]
        now = obj.animation_data.action.name
        gone = s["after"] not in bpy.data.actions
        log(f"after one undo: the action is {now}; {s['after']} {'is gone' if gone else 'is still there'}")
        finish(0 if now == s["before"] and gone else 1)
    return None


bpy.app.timers.register(step, first_interval=2.0)
