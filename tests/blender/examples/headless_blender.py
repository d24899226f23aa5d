"""MotionTensor headless: import a folder of clips, build the model, synthesize, compare, render, save.

    blender --background --python headless_blender.py -- CLIP_FOLDER OUT_FOLDER

The MotionTensor extension must be installed and enabled.  HDM05 AMC clips
find their ASF skeleton beside them or in a sibling ``asf/`` folder.
"""
import json
import sys
from pathlib import Path

import bpy

clips, out = (Path(arg) for arg in sys.argv[sys.argv.index("--") + 1:][:2])
out.mkdir(parents=True, exist_ok=True)

# 1. Import every clip of the folder: one armature per skeleton, one Action per clip, every captured
#    frame keyed for the model (Use Clip Frame Rate; the scene takes the clips' rate).
names = sorted(p.name for p in clips.iterdir() if p.suffix.lower() in (".amc", ".bvh"))
bpy.ops.motion_tensor.import_clips(directory=str(clips), files=[{"name": n} for n in names],
                                   use_clip_frame_rate=True)
settings = bpy.context.scene.motion_tensor
for clip in settings.clips:  # labels come from the HDM05/CMU file names; set them here if yours differ
    print(f"{clip.name}: actor {clip.actor}, style {clip.style}, repetition {clip.repetition}")

# 2. Build: preprocess, DTW-align to the reference, stack the tensor, N-mode SVD.  Repetitions: Common
#    keeps the first k takes of every actor and style when their counts differ (the summary says which).
settings.representation = 'quaternion'
bpy.ops.motion_tensor.build_model()
print(f"model {settings.tensor_shape}, E_total {settings.e_total:.3f} deg")

# 3. Synthesize an equal blend of the styles onto the target armature (a new Action).
styles = sorted({clip.style for clip in settings.clips})
bpy.ops.motion_tensor.synthesize(weights=json.dumps({"style": {s: 1 / len(styles) for s in styles}}))
print(f"synthesized {settings.target.animation_data.action.name!r}")

# 4. Compare the first clip with its reconstruction at reduced ranks (at most the model's), and render
#    the three at a fifth, half and four fifths of the compared clip (Compare set the scene's range to it).
full = {rank.name: rank.maximum for rank in settings.mode_ranks}
ranks = f"frame={min(20, full['frame'])} dof={min(26, full['dof'])}"
bpy.ops.motion_tensor.compare(clip_index=0, ranks=ranks)
print(f"{settings.compare_clip} at {settings.compare_ranks}: E_mot {settings.compare_e_mot:.3f} deg")
end = bpy.context.scene.frame_end
frames = " ".join(str(max(1, round(end * part))) for part in (0.2, 0.5, 0.8))
bpy.ops.motion_tensor.render_comparison(filepath=str(out / "compare.png"), frames=frames)

# 5. Save: the model is packed inside the .blend, the sliders work after reopening it.
bpy.ops.wm.save_as_mainfile(filepath=str(out / "motion_model.blend"))
