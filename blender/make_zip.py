#!/usr/bin/env python3
"""Packs the add-on for Blender's Edit ▸ Preferences ▸ Add-ons ▸ Install…:

    python3 blender/make_zip.py [OUT.zip]      # default: blender/inbetween-blender.zip

The zip holds the `inbetween/` folder (its Python files only), as Blender expects.
"""

import pathlib
import sys
import zipfile

HERE = pathlib.Path(__file__).resolve().parent
out = pathlib.Path(sys.argv[1]) if len(sys.argv) > 1 else HERE / "inbetween-blender.zip"
with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as z:
    for path in sorted((HERE / "inbetween").glob("*.py")):
        z.write(path, f"inbetween/{path.name}")
print(f"wrote {out}")
