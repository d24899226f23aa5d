"""The same job through the core Python API (no Blender): python core_api.py CLIP_FOLDER OUT_FOLDER"""
import sys
from pathlib import Path

import motion_tensor as mt

clips, out = (Path(arg) for arg in sys.argv[1:3])
out.mkdir(parents=True, exist_ok=True)

motions = mt.load_many(clips)                 # every .amc/.bvh in the folder, labelled by file name
tensor = mt.build_tensor(motions)             # modes frame, dof, actor, style, repetition
model = mt.MotionModel(tensor)                # N-mode SVD
print(f"tensor {tensor.data.shape}, labels {tensor.labels}")
if tensor.reference.get("unused"):            # uneven takes: the first k of every actor and style
    print(f"{tensor.reference['takes']}: {', '.join(tensor.reference['unused'])}")

small = model.truncate({mode: min(rank, model.full_ranks[mode])  # at most a short model's ranks
                        for mode, rank in {"frame": 20, "dof": 26}.items()})
clip = tensor.cells()[0]
error = mt.e_mot(tensor.motion(clip), small.reconstruct(clip))
print(f"{small.memory_percent():.1f} % memory: E_total {small.e_total():.3f} deg, "
      f"E_mot of {tensor.motion(clip).name} {error:.3f} deg")

styles = tensor.labels["style"]
blend = model.synthesize({"style": {s: 1 / len(styles) for s in styles}})
mt.save_bvh(blend, out / "style_blend.bvh")   # opens in any BVH tool, Blender included
model.save(out / "motion_model.npz")          # mt.load_model() reads it back
