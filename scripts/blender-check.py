# Imports a celcap BVH or glTF/GLB into Blender and prints its bone count and frame count.
# Usage: blender -b --factory-startup --python scripts/blender-check.py -- FILE [BONES FRAMES]
# With BONES and FRAMES it exits 1 unless the import has exactly that many bones and frames.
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

argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
if not argv:
    print("usage: blender -b --python blender-check.py -- FILE [BONES FRAMES]")
    sys.exit(2)
path = argv[0]
bpy.ops.wm.read_factory_settings(use_empty=True)
if path.lower().endswith(".bvh"):
    bpy.ops.import_anim.bvh(filepath=path, update_scene_fps=True, update_scene_duration=True)
else:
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
