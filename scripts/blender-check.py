# Imports a celcap BVH or glTF/GLB into Blender and prints its bone count and frame count.
# Usage: blender -b --factory-startup --python scripts/blender-check.py -- FILE [BONES FRAMES [FPS]]
# With BONES and FRAMES it exits 1 unless the import has exactly that many bones and frames.
# glTF has times, not frames: Blender samples them at the scene's frame rate, so give the shot's
# FPS (default 24) to count the shot's frames. A BVH sets the scene's rate itself.
import builtins
import sys

import bpy

_open = builtins.open


def _open_without_u(file, mode="r", *args, **kwargs):
    # Blender 3.4's BVH importer opens files with mode 'rU', which Python 3.11 rejects.
    if isinstance(mode, str) and "U" in mode:
        mode = mode.replace("U", "")
    return _open(file, mode, *args, **kwargs)


builtins.open = _open_without_u

try:
    # Blender 3.4's glTF importer uses numpy.bool, removed in numpy 1.24 (Debian 12's).
    import numpy

    if "bool" not in numpy.__dict__:
        numpy.bool = bool
except ImportError:
    numpy = None  # the glTF importer needs numpy (Debian: python3-numpy); the BVH one does not

argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
if not argv:
    print("usage: blender -b --python blender-check.py -- FILE [BONES FRAMES]")
    sys.exit(2)
path = argv[0]
bpy.ops.wm.read_factory_settings(use_empty=True)
if path.lower().endswith(".bvh"):
    bpy.ops.import_anim.bvh(filepath=path, update_scene_fps=True, update_scene_duration=True)
else:
    if numpy is None:
        print("CELCAP-CHECK skipped: Blender's glTF importer needs numpy (Debian: python3-numpy)")
        sys.exit(3)
    fps = float(argv[3]) if len(argv) >= 4 else 24.0
    scene = bpy.context.scene
    scene.render.fps = max(1, int(round(fps)))
    scene.render.fps_base = scene.render.fps / fps
    bpy.ops.import_scene.gltf(filepath=path)
arms = [o for o in bpy.context.scene.objects if o.type == "ARMATURE"]
bones = sum(len(a.data.bones) for a in arms)
frames = 0
for a in arms:
    ad = a.animation_data
    if ad and ad.action:
        start, end = ad.action.frame_range
        frames = max(frames, int(round(end - start)) + 1)
meshes = sum(1 for o in bpy.context.scene.objects if o.type == "MESH")
print(f"CELCAP-CHECK {path}: armatures={len(arms)} bones={bones} frames={frames} meshes={meshes}")
if len(argv) >= 3:
    want_bones, want_frames = int(argv[1]), int(argv[2])
    ok = bones == want_bones and frames == want_frames
    print("CELCAP-CHECK", "ok" if ok else f"MISMATCH: want bones={want_bones} frames={want_frames}")
    sys.exit(0 if ok else 1)
