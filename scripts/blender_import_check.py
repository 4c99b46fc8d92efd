# Imports an exported BVH and glb into Blender and checks the bones against the body's FK joints.
#   blender -b --factory-startup --python-exit-code 1 --python scripts/blender_import_check.py -- \
#       motion.bvh motion.glb expected.json
# expected.json (write_export_samples): fps, frames, names [J], bvh_units_per_metre, joints [F][J][3] metres in the
# export frame (+Y up). Checks, for each file: one armature with exactly the J bones named `names`, the frame count,
# and each bone's head world position at a few frames against the expected joint, < 1 cm; for the glb also the
# skinned mesh (an Armature modifier, the joints as vertex groups, and every sampled posed vertex of expected.json
# near a vertex of the evaluated mesh, < 1 cm).
#
# The mapping asserted: export frame (x, y, z) -> Blender world (x, -z, y), for both files.
#   BVH: Blender's importer with its defaults axis_forward='-Z', axis_up='Y' (the export frame's +Y becomes
#        Blender's +Z up, its -Z Blender's +Y), global_scale = 1 / bvh_units_per_metre (the file is in cm), frame
#        f of the file (0-based) at scene frame 1 + f (frame_start=1).
#   glb: Blender's glTF importer always converts glTF's Y up to Blender's Z up the same way; metres as they are;
#        the scene's fps is set to the file's rate first (the importer turns seconds into frames at scene.render.fps,
#        24 by default), and keyframe time t lands on scene frame round(t * fps) + GLTF_FRAME_OFFSET (measured on
#        Blender 3.4: see below).
# Exit status 0 when everything holds, 1 otherwise (with the reasons printed).
import builtins
import json
import sys

import bpy
from mathutils import Vector

TOLERANCE_M = 0.01


def fail(msg):
    print("blender_import_check: FAIL: " + msg)
    sys.stdout.flush()
    sys.exit(1)


argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
if len(argv) != 3:
    fail("usage: blender -b --python blender_import_check.py -- motion.bvh motion.glb expected.json")
bvh_path, glb_path, expected_path = argv
with open(expected_path) as f:
    expected = json.load(f)
fps = float(expected["fps"])
frames = int(expected["frames"])
names = list(expected["names"])
joints = expected["joints"]
print("blender_import_check: Blender %s; %d joints, %d frames at %g fps; %s" % (
    bpy.app.version_string, len(names), frames, fps, expected.get("export_frame", "")))

# Blender 3.4's BVH importer opens the file with mode 'rU', which Python 3.11 refuses: drop the 'U'.
_open = builtins.open


def _open_without_u(file, mode="r", *args, **kwargs):
    if isinstance(mode, str) and "U" in mode:
        mode = mode.replace("U", "") or "r"
    return _open(file, mode, *args, **kwargs)


builtins.open = _open_without_u

# Debian's Blender 3.4 glTF importer uses numpy's `np.bool`, which numpy 1.24 (Debian 12's) removed: restore the alias.
import numpy

if "bool" not in vars(numpy):
    numpy.bool = bool


def to_blender(p):
    x, y, z = p
    return Vector((x, -z, y))


def reset_scene():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.fps = int(round(fps))
    scene.render.fps_base = scene.render.fps / fps
    return scene


def imported_armature():
    arms = [o for o in bpy.context.scene.objects if o.type == "ARMATURE"]
    if len(arms) != 1:
        fail("expected one armature, found %d" % len(arms))
    return arms[0]


def keyframe_frames(arm):
    action = arm.animation_data.action if arm.animation_data else None
    if action is None:
        fail("%s has no action" % arm.name)
    frames_seen = set()
    for fc in action.fcurves:
        for k in fc.keyframe_points:
            frames_seen.add(round(k.co[0], 3))
    return sorted(frames_seen)


def check(label, arm, first_frame):
    problems = []
    bones = [b.name for b in arm.data.bones]
    if len(bones) != len(names):
        problems.append("%d bones, expected %d" % (len(bones), len(names)))
    if set(bones) != set(names):
        problems.append("bone names differ: missing %s, extra %s" % (
            sorted(set(names) - set(bones)), sorted(set(bones) - set(names))))
    keys = keyframe_frames(arm)
    if len(keys) != frames:
        problems.append("%d keyframed frames, expected %d (%s .. %s)" % (len(keys), frames, keys[0], keys[-1]))
    elif abs(keys[0] - first_frame) > 1e-3 or abs(keys[-1] - (first_frame + frames - 1)) > 1e-3:
        problems.append("keyframes at %s .. %s, expected %d .. %d" % (keys[0], keys[-1], first_frame,
                                                                      first_frame + frames - 1))
    worst = 0.0
    scene = bpy.context.scene
    for f in sorted({0, frames // 3, frames // 2, frames - 1}):
        scene.frame_set(first_frame + f)
        for j, name in enumerate(names):
            pb = arm.pose.bones.get(name)
            if pb is None:
                continue
            head = arm.matrix_world @ pb.head
            err = (head - to_blender(joints[f][j])).length
            worst = max(worst, err)
            if err > TOLERANCE_M:
                problems.append("frame %d bone %s: head %s, expected %s (%.4f m off)" % (
                    f, name, tuple(round(v, 4) for v in head), tuple(round(v, 4) for v in to_blender(joints[f][j])),
                    err))
    if label == "glb":  # the body mesh, skinned to this armature
        meshes = [o for o in scene.objects if o.type == "MESH"]
        if len(meshes) != 1:
            problems.append("%d mesh objects, expected 1" % len(meshes))
        else:
            mesh = meshes[0]
            mods = [m for m in mesh.modifiers if m.type == "ARMATURE" and m.object == arm]
            if not mods:
                problems.append("the mesh %s has no armature modifier for %s" % (mesh.name, arm.name))
            groups = {g.name for g in mesh.vertex_groups}
            if not groups or not groups <= set(names):
                problems.append("the mesh's vertex groups are not the joints: %s" % sorted(groups - set(names)))
            # The skinned surface: each sampled posed vertex has a vertex of the evaluated mesh within tolerance.
            worst_v = 0.0
            for sample in expected.get("vertex_samples", []):
                scene.frame_set(first_frame + int(sample["frame"]))
                depsgraph = bpy.context.evaluated_depsgraph_get()
                evaluated = mesh.evaluated_get(depsgraph)
                co = numpy.array([tuple(evaluated.matrix_world @ v.co) for v in evaluated.to_mesh().vertices])
                evaluated.to_mesh_clear()
                for p in sample["points"]:
                    d = float(numpy.sqrt(((co - numpy.array(tuple(to_blender(p)))) ** 2).sum(1)).min())
                    worst_v = max(worst_v, d)
                    if d > TOLERANCE_M:
                        problems.append("frame %d: no skinned vertex within %g m of %s (%.4f m)" % (
                            sample["frame"], TOLERANCE_M, tuple(round(v, 4) for v in p), d))
            print("blender_import_check: glb mesh %s: %d vertices, %d vertex groups, worst sampled skinned vertex "
                  "%.2e m" % (mesh.name, len(mesh.data.vertices), len(groups), worst_v))
    print("blender_import_check: %s: %d bones, %d keyframed frames (scene frames %s .. %s), worst head error "
          "%.2e m" % (label, len(bones), len(keys), keys[0], keys[-1], worst))
    return problems[:20]


problems = []

# BVH.
reset_scene()
scale = 1.0 / float(expected["bvh_units_per_metre"])
bpy.ops.import_anim.bvh(filepath=bvh_path, global_scale=scale, frame_start=1, use_fps_scale=False,
                        update_scene_fps=False, update_scene_duration=True, rotate_mode="NATIVE",
                        axis_forward="-Z", axis_up="Y")
problems += ["bvh: " + p for p in check("bvh", imported_armature(), 1)]

# glb.
GLTF_FRAME_OFFSET = 0  # Blender 3.4's glTF importer puts time 0 on scene frame 0
reset_scene()
bpy.ops.import_scene.gltf(filepath=glb_path)
problems += ["glb: " + p for p in check("glb", imported_armature(), GLTF_FRAME_OFFSET)]

if problems:
    fail("\n  ".join([""] + problems))
print("blender_import_check: OK (bvh and glb match the FK joints to < %g m)" % TOLERANCE_M)
sys.stdout.flush()
sys.exit(0)
