"""MotionTensor headless: a synthesized style blend put on your own character (a Rigify metarig).

    blender --background --python your_character.py -- OUT_FOLDER

The MotionTensor extension must be installed and enabled (Rigify ships with
Blender).  The script builds the demo model from the procedural clip set,
synthesizes a 50/50 style blend, retargets it onto Rigify's human metarig
with the feet held in contact, saves the bone map as a preset and exports
the character's animation as FBX.
"""
import json
import sys
from pathlib import Path

import addon_utils
import bpy

sys.path.insert(0, str(Path(__file__).parent))
from demo_model import build_demo_model  # noqa: E402  (demo_model.py, beside this script)

out = Path(sys.argv[sys.argv.index("--") + 1])
out.mkdir(parents=True, exist_ok=True)

# 1. A model: the procedural clip set written as BVH, imported, labelled and built (or import your clips).
settings = build_demo_model(out)

# 2. A 50/50 style blend, keyed on the synthesis target.
styles = sorted({clip.style for clip in settings.clips})
bpy.ops.motion_tensor.synthesize(weights=json.dumps({"style": {s: 1 / len(styles) for s in styles}}))

# 3. Your character: here Rigify's human metarig.
addon_utils.enable("rigify", default_set=True)
bpy.ops.object.armature_human_metarig_add()
character = bpy.context.object

# 4. Retarget: bones paired by name and shape, feet held where they land, one new Action on the character.
bpy.ops.motion_tensor.retarget(target=character.name)
rig = settings.retarget
mapped = [p for p in rig.bone_map if p.target_bone]
print(f"{character.animation_data.action.name!r}: {len(mapped)} of {len(rig.bone_map)} joints mapped, "
      f"{rig.feet_summary}")  # toe speed near the floor and lowest toe, before -> after Fix Feet
bpy.ops.motion_tensor.save_bone_map(filepath=str(out / "metarig_map.json"))  # Load Bone Map reuses it

# 5. To a game engine: the character's animation as FBX, through Blender's exporter.
for obj in bpy.context.view_layer.objects:
    obj.select_set(obj == character)
bpy.ops.export_scene.fbx(filepath=str(out / "character.fbx"), use_selection=True, object_types={'ARMATURE'},
                         add_leaf_bones=False, bake_anim_use_all_actions=False, bake_anim_use_nla_strips=False)
bpy.ops.wm.save_as_mainfile(filepath=str(out / "character.blend"))
