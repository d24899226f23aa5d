"""The demo model the headless examples start from; a script beside this file imports it.

MotionTensor's procedural clip set (2 actors x 2 styles x 2 takes) is written as BVH to
OUT_FOLDER/clips, imported with every captured frame keyed for the model, labelled and built.
The MotionTensor extension must be installed and enabled.
"""
import importlib

import bpy


def extension_core():
    """The installed extension's core package (``motion_tensor``, as the extension bundles it)."""
    extension = next(name for name in bpy.context.preferences.addons.keys() if name.endswith(".motion_tensor"))
    return importlib.import_module(extension + ".motion_tensor")


def build_demo_model(out):
    """Build the demo model in the scene from clips written under ``out`` (a ``pathlib.Path``);
    returns the scene's MotionTensor settings."""
    core = extension_core()
    motions = core.synthetic_motions(n_actors=2, n_styles=2, n_repetitions=2)
    (out / "clips").mkdir(parents=True, exist_ok=True)
    for motion in motions:
        core.save_bvh(motion, out / "clips" / f"{motion.name}.bvh")
    bpy.ops.motion_tensor.import_clips(directory=str(out / "clips"), files=[{"name": f"{m.name}.bvh"} for m in motions],
                                       use_clip_frame_rate=True)  # every captured frame keyed for the model
    settings = bpy.context.scene.motion_tensor
    labels = {m.name: m.labels for m in motions}
    for clip in settings.clips:
        clip.actor, clip.style, clip.repetition = (str(labels[clip.name][k]) for k in ("actor", "style", "repetition"))
    bpy.ops.motion_tensor.build_model()
    return settings
