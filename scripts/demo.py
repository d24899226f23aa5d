"""The Blender half of ``make demo``: clips -> model -> synthesis -> comparison, through the operators.

Run with the ``bpy`` module (or ``blender --background --python``)::

    .venv/bin/python scripts/demo.py --data ../shared/mocap --out out

It imports the demo clips (style {grabHighR, depositFloorR} x 5 actors x 3
repetitions of HDM05; without them, the procedural clip set of
:mod:`motion_tensor.synthetic`, labelled synthetic) with every captured
frame keyed (Use Clip Frame Rate: the model gets the capture's detail),
builds the model, shows a clip next to its reconstruction at reduced ranks,
synthesizes a 50/50 style blend, and writes

* ``out/demo.blend`` -- the clips, the original / reconstructed / synthesized
  armatures and Actions, the model packed inside;
* ``out/compare.png`` -- original | reconstruction | style blend, one row per frame.

Run as a script, the working tree is imported as a package (as Blender
imports an extension), so the operators' relative imports work without
installing anything.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import shutil
import sys
import tempfile
from pathlib import Path

#: Package name the working tree is imported under when this file runs as a script.
PACKAGE = "motion_tensor_extension"
DEMO_STYLES = ("grabHighR", "depositFloorR")
#: Ranks of the demo's reconstruction: visibly truncated, still recognisable.
DEMO_RANKS = "frame=12 dof=16"


def import_working_tree(package: str = PACKAGE):
    """The repository this file lives in, imported as package ``package`` (through a symlink)."""
    if package in sys.modules:
        return sys.modules[package]
    root = Path(__file__).resolve().parents[1]
    folder = Path(tempfile.mkdtemp(prefix="motion-tensor-demo-"))
    (folder / package).symlink_to(root, target_is_directory=True)
    sys.path.insert(0, str(folder))
    return importlib.import_module(package)


def _import_real_clips(bpy, paths) -> None:
    by_folder: dict[Path, list[str]] = {}
    for path in paths:
        by_folder.setdefault(path.parent, []).append(path.name)
    for folder, names in by_folder.items():
        bpy.ops.motion_tensor.import_clips(directory=str(folder), files=[{"name": n} for n in names],
                                           use_clip_frame_rate=True)


def _import_synthetic_clips(bpy, core, folder: Path) -> None:
    """Write the synthetic clip set as BVH (our writer), import it, label the clips from the set."""
    from_set = core.synthetic.synthetic_motions(n_actors=5, n_styles=2, n_repetitions=3)
    folder.mkdir(parents=True, exist_ok=True)
    for motion in from_set:
        core.save_bvh(motion, folder / f"{motion.name}.bvh")
    bpy.ops.motion_tensor.import_clips(directory=str(folder),
                                       files=[{"name": f"{m.name}.bvh"} for m in from_set],
                                       use_clip_frame_rate=True)
    labels = {m.name: m.labels for m in from_set}
    for clip in bpy.context.scene.motion_tensor.clips:
        entry = labels[clip.name]
        clip.actor, clip.style, clip.repetition = entry["actor"], entry["style"], str(entry["repetition"])


def run(data: Path, out: Path, package) -> dict:
    """Drive the operators; returns what was made (names, E_mot, paths)."""
    import bpy
    core = importlib.import_module(package.__name__ + ".motion_tensor")
    demo = importlib.import_module(package.__name__ + ".motion_tensor.__main__")
    out.mkdir(parents=True, exist_ok=True)
    bpy.ops.wm.read_homefile(use_empty=True)
    paths = demo.demo_clip_paths(data)
    synthetic = not paths
    if synthetic:
        print(demo.NO_DATA_MESSAGE.format(data=data))
        importlib.import_module(core.__name__ + ".synthetic")
        _import_synthetic_clips(bpy, core, out / "synthetic_clips")
        styles = ("grab", "deposit")
    else:
        _import_real_clips(bpy, paths)
        styles = DEMO_STYLES
    scene = bpy.context.scene
    settings = scene.motion_tensor
    bpy.ops.motion_tensor.build_model()
    bpy.ops.motion_tensor.compare(clip_index=0, ranks=DEMO_RANKS)
    bpy.ops.motion_tensor.synthesize(weights=json.dumps({"style": {s: 0.5 for s in styles}}),
                                     action_name=f"Style blend {styles[0]} 50% {styles[1]} 50%")
    n_frames = scene.frame_end
    frames = " ".join(str(max(1, round(n_frames * k / 4))) for k in (1, 2, 3))
    compare_png = out / "compare.png"
    bpy.ops.motion_tensor.render_comparison(filepath=str(compare_png), frames=frames, resolution=320)
    scene["motion_tensor_demo"] = "synthetic clips (motion_tensor.synthetic)" if synthetic else str(data)
    blend = out / "demo.blend"
    blend.unlink(missing_ok=True)  # overwriting would leave the previous run as demo.blend1
    bpy.ops.wm.save_as_mainfile(filepath=str(blend), compress=True)  # 30 clips of keys: ~90 MB raw
    return {"clips": len(settings.clips), "tensor": settings.tensor_shape, "synthetic": synthetic,
            "compared": settings.compare_clip, "ranks": settings.compare_ranks,
            "e_mot": settings.compare_e_mot, "memory_percent": settings.compare_memory_percent,
            "synthesis": settings.target.animation_data.action.name,
            "blend": str(blend), "png": str(compare_png)}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="scripts/demo.py", description=__doc__.splitlines()[0])
    parser.add_argument("--data", required=True, help="folder of the mocap clips (MOTION_TENSOR_DATA)")
    parser.add_argument("--out", required=True, help="folder for demo.blend and compare.png")
    # blender --background --python scripts/demo.py -- --data ... passes its own arguments first
    args = parser.parse_args(argv if argv is not None else
                             (sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:]))
    package = import_working_tree()
    package.register()
    try:
        made = run(Path(args.data), Path(args.out), package)
    finally:
        package.unregister()
    label = " (SYNTHETIC clips)" if made["synthetic"] else ""
    print(f"demo{label}: {made['clips']} clips -> {made['tensor']}")
    print(f"  {made['compared']} at {made['ranks']}: E_mot {made['e_mot']:.3f} deg, "
          f"{made['memory_percent']:.2f} % memory")
    print(f"  style blend: {made['synthesis']!r}")
    print(f"  wrote {made['blend']} and {made['png']}")
    return 0


def exit_after(main, remove=()) -> None:
    """Run ``main()`` and leave with its status (1 if it raised, with the traceback printed), the
    throw-away folders in ``remove`` deleted first (``os._exit`` skips every clean-up)."""
    status = 1
    try:
        status = main()
    except BaseException:
        import traceback
        traceback.print_exc()
    finally:
        # Blender hangs at interpreter exit while classes are registered, and may still hold
        # handlers after unregister: leave without the interpreter's shutdown.
        sys.stdout.flush()
        sys.stderr.flush()
        for folder in remove:
            shutil.rmtree(folder, ignore_errors=True)
        os._exit(status)


if __name__ == "__main__":
    exit_after(main)
