"""Run inside Blender, with a fresh user folder: prints what the installed module links and
bends a bar through the installed add-on.
  -- --zip Z: zip_install.sh; installs Z with Blender's own (3.4-4.1) add-on installer into
     BLENDER_USER_SCRIPTS and enables it.
  -- --extension: test-chroot.sh; Blender 4.2+'s `blender --command extension install-file -e`
     installed and enabled it beforehand, as bl_ext.user_default.tetdeform."""
import os
import subprocess
import sys

import addon_utils
import bpy

args = sys.argv[sys.argv.index("--") + 1:]
if "--zip" in args:
    zip_file = os.path.abspath(args[args.index("--zip") + 1])
    bpy.ops.preferences.addon_install(filepath=zip_file)
    module = addon_utils.enable("tetdeform", default_set=True, handle_error=lambda e: print(e))
    user_folder = os.environ["BLENDER_USER_SCRIPTS"]
else:
    name = "bl_ext.user_default.tetdeform"
    module = sys.modules.get(name) if name in bpy.context.preferences.addons else None
    user_folder = bpy.utils.user_resource('EXTENSIONS')
if module is None:
    raise RuntimeError("the installed tetdeform add-on did not enable")
installed = os.path.dirname(module.__file__)
if not installed.startswith(user_folder):
    raise RuntimeError(f"tetdeform was loaded from {installed}, not from the installed package")
native = module._native.__file__
print(f"install test: installed into {installed}\nldd {os.path.basename(native)}:")
print(subprocess.run(["ldd", native], capture_output=True, text=True).stdout)
# Bind below tetrahedralizes the bar's surface in this executable (unpacked without its mode bits).
print(f"ldd {os.path.basename(module.mesher.EXECUTABLE)}:")
print(subprocess.run(["ldd", module.mesher.EXECUTABLE], capture_output=True, text=True).stdout)

bpy.ops.mesh.tetdeform_bar_add(cells=(4, 4, 16), size=(1.0, 1.0, 4.0))
bar = bpy.context.active_object
bar.vertex_groups.new(name="Top").add(
    [v.index for v in bar.data.vertices if v.co.z > 4 - 1e-4], 1.0, 'REPLACE')
bar.vertex_groups.new(name="Bottom").add(
    [v.index for v in bar.data.vertices if v.co.z < 1e-4], 1.0, 'REPLACE')
bpy.ops.object.tetdeform_bind()
bar.tetdeform.anchor_group = "Bottom"
bar.vertex_groups.active_index = bar.vertex_groups["Top"].index
bpy.ops.object.tetdeform_handle_add()
empty = bar.tetdeform.handles[0].control
empty.location.x += 1.0
bpy.ops.object.tetdeform_solve()
s = bar.tetdeform
if s.stat_status != "converged" or s.stat_inverted != 0 or s.stat_handle_error > 1e-6:
    raise RuntimeError(f"the installed add-on did not solve: {s.stat_status}")
print(f"install test: passed (bar bent: {s.stat_iterations} iterations, volume ratio "
      f"{s.stat_volume_ratio:.4f}, 0 inverted tets)")
# The solve factorized with the zip's own CHOLMOD (opened at run time from tetdeform/lib), next
# to any CHOLMOD this Blender links itself (5.2 links SuiteSparse 7's).
with open("/proc/self/maps") as maps:
    cholmods = sorted({line.split()[-1] for line in maps if "/libcholmod.so" in line})
print("install test: CHOLMOD libraries in this Blender:", ", ".join(cholmods))
if not any(path.startswith(os.path.realpath(installed)) for path in cholmods):
    raise RuntimeError(f"the solve did not use the bundled CHOLMOD of {installed}")
