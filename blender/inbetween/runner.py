# SPDX-License-Identifier: MIT OR Apache-2.0
"""Finding and running the `inbetween` program as a child process."""

import json
import os
import shutil
import subprocess
import tempfile
import time

METHODS = {"PCMRL": "pcmrl", "CUBIC": "cubic", "LERP": "lerp"}

NO_MODEL_ADVICE = (
    "Pick Cubic or LERP, use the bundled character (its model is built in: "
    "Add Bundled Character), or open this armature in Inbetween and train one "
    "(Open in Inbetween, then Model ▸ Adapt to this character…)"
)


class RunError(Exception):
    pass


def find_binary(configured):
    """The `inbetween` program: the add-on preference when set, else the one on PATH."""
    if configured:
        path = os.path.abspath(os.path.expanduser(configured))
        if os.path.isfile(path) and os.access(path, os.X_OK):
            return path
        raise RunError(
            f"the Inbetween program set in the add-on preferences ({configured}) is not an executable file"
        )
    found = shutil.which("inbetween")
    if found:
        return found
    raise RunError(
        "the `inbetween` program is not on PATH: install it (`cargo install --path .` in its repository) "
        "or set its path in Edit ▸ Preferences ▸ Add-ons ▸ Inbetween"
    )


def _last_lines(text, n=3):
    lines = [ln.strip() for ln in text.strip().splitlines() if ln.strip()]
    return " ".join(lines[-n:]) if lines else ""


def explain(stderr, method):
    """A message for the status bar from the program's error output."""
    text = stderr.strip()
    if method == "PCMRL" and "no model for this skeleton" in text:
        return "no learned model for this armature's skeleton (`inbetween models` lists none for it). " + NO_MODEL_ADVICE
    last = _last_lines(text)
    if last.lower().startswith("error:"):
        last = last[6:].strip()
    return f"Inbetween failed: {last or 'no message'}"


class Job:
    """One `inbetween interpolate` run in a scratch folder; poll() never blocks."""

    def __init__(self, binary, request, method, contacts, keep_files=False):
        self.method = method
        self.keep_files = keep_files
        self.dir = tempfile.mkdtemp(prefix="inbetween-blender-")
        self.skeleton = os.path.join(self.dir, "skeleton.bvh")
        self.keys = os.path.join(self.dir, "keys.json")
        self.output = os.path.join(self.dir, "filled.bvh")
        with open(self.skeleton, "w", encoding="utf-8") as f:
            f.write(request.skeleton_bvh)
        with open(self.keys, "w", encoding="utf-8") as f:
            f.write(request.keys_json)
        self.command = [
            binary,
            "interpolate",
            self.skeleton,
            "--keys",
            self.keys,
            "--method",
            METHODS[method],
            "--contacts",
            "auto" if contacts else "none",
            # The skeleton file is written in metres and with Blender's ground at y = 0.
            "--units",
            "m",
            "--floor",
            "file",
            "-o",
            self.output,
        ]
        self._err = open(os.path.join(self.dir, "stderr.txt"), "w+", encoding="utf-8")
        self.started = time.monotonic()
        try:
            self.proc = subprocess.Popen(
                self.command,
                stdin=subprocess.DEVNULL,
                stdout=subprocess.DEVNULL,
                stderr=self._err,
            )
        except OSError as e:
            self._err.close()
            self.cleanup(force=True)
            raise RunError(f"could not start {binary}: {e}") from e
        self.returncode = None

    def elapsed(self):
        return time.monotonic() - self.started

    def poll(self):
        """None while running, else the exit status."""
        if self.returncode is None:
            self.returncode = self.proc.poll()
        return self.returncode

    def wait(self):
        self.returncode = self.proc.wait()
        return self.returncode

    def stderr(self):
        self._err.flush()
        self._err.seek(0)
        return self._err.read()

    def cancel(self):
        if self.poll() is None:
            self.proc.kill()
            self.proc.wait()
        self.cleanup(force=True)

    def cleanup(self, force=False):
        try:
            self._err.close()
        except (AttributeError, OSError):
            pass
        if force or not self.keep_files:
            shutil.rmtree(self.dir, ignore_errors=True)


def run_quick(command, timeout=30):
    """A short program run (listing models, inspecting a file): (exit status, stdout, stderr)."""
    try:
        out = subprocess.run(command, stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=timeout)
    except (OSError, subprocess.TimeoutExpired) as e:
        raise RunError(f"{os.path.basename(command[0])} {command[1]}: {e}") from e
    return out.returncode, out.stdout, out.stderr


def find_model(binary, skeleton_bvh):
    """Whether `interpolate --method pcmrl` finds a model for this skeleton, as the program finds
    it, and which: (found, message)."""
    folder = tempfile.mkdtemp(prefix="inbetween-blender-model-")
    try:
        skel = os.path.join(folder, "skeleton.bvh")
        with open(skel, "w", encoding="utf-8") as f:
            f.write(skeleton_bvh)
        # Two rest keys two frames apart: enough for the program to look the model up and load it.
        probe_keys = os.path.join(folder, "probe.json")
        offset = skeleton_bvh.split("OFFSET", 1)[1].split()[:3]
        position = [float(v) for v in offset]
        with open(probe_keys, "w", encoding="utf-8") as f:
            json.dump(
                {
                    "fps": 30,
                    "frames": 3,
                    "keys": [
                        {"frame": 0, "root_position": position},
                        {"frame": 2, "root_position": position},
                    ],
                },
                f,
            )
        rc, _, err = run_quick(
            [binary, "interpolate", skel, "--keys", probe_keys, "--method", "pcmrl", "--units", "m", "--floor", "file", "-o", os.path.join(folder, "probe.bvh")]
        )
        if rc != 0:
            if "no model for this skeleton" in err:
                return False, "No learned model for this skeleton. " + NO_MODEL_ADVICE
            return False, explain(err, "PCMRL")
        rc, out, _ = run_quick([binary, "inspect", skel, "--units", "m", "--floor", "file"])
        fingerprint = ""
        for line in out.splitlines():
            if line.startswith("fingerprint:"):
                fingerprint = line.split(":", 1)[1].strip()
        rc, listing, _ = run_quick([binary, "models"])
        for line in listing.splitlines():
            cells = line.split()
            if cells and fingerprint and cells[0] == fingerprint:
                where = "Bundled" if cells[-1] == "bundled" else "User"
                return True, f"{where} model {fingerprint[:8]} fits"
        return True, "A model for the same joints and hierarchy (offsets differ)"
    finally:
        shutil.rmtree(folder, ignore_errors=True)
