"""A comparison video's render time per frame against Blender's own render of the same scene and frames.

Target (issue 15 §1): ``render_comparison`` to ``.mp4`` costs at most 1.3x
per frame what a bare ``bpy.ops.render.render(animation=True)`` of the same
figures and frames costs (Workbench, 960x540, H.264): framing, ground,
captions, frame counter and moving the finished file add little beyond
Blender's rendering.

The comparison is the demo model's (the procedural clip set of
:mod:`motion_tensor.synthetic`, 5 actors x 2 styles x 3 repetitions, so no
data is needed) first clip at ``frame=12 dof=16``; the peer renders the two
compared armatures with their boxes through an orthographic camera into an
H.264 file, in a scene of its own, nothing else.  Runs interleave, the best
of each is kept (the machine is shared).

Run: ``.venv/bin/python benchmarks/blender_render.py``
"""

from __future__ import annotations

import importlib
import math
import os
import sys
import tempfile
import time
from pathlib import Path

# Extensions and preferences must not touch the real user's folders.
HOME = os.environ["HOME"] = tempfile.mkdtemp(prefix="motion-tensor-bench-home-")

import bpy  # noqa: E402
from common import REPO_ROOT, load_demo_module  # noqa: E402  (this checkout's core on the path)

TARGET_RATIO = 1.3
SIZE = (960, 540)
RUNS = 3


def comparison_scene(package, folder: Path) -> None:
    demo = load_demo_module()
    core = importlib.import_module(package.__name__ + ".motion_tensor")
    bpy.ops.wm.read_homefile(use_empty=True)
    demo._import_synthetic_clips(bpy, core, folder / "clips")
    bpy.ops.motion_tensor.build_model()
    bpy.ops.motion_tensor.compare(clip_index=0, ranks="frame=12 dof=16")


def operator_render(package, path: str) -> float:
    """The operator's path at 960x540: what render_comparison runs for a .mp4, timed whole."""
    compare = importlib.import_module(package.__name__ + ".operators.work.compare")
    render = importlib.import_module(package.__name__ + ".operators.render")
    start = time.perf_counter()
    figures, captions = compare.compared_figures(bpy.context.scene)
    render.render_animation(bpy.context, figures, captions, path, SIZE)
    return time.perf_counter() - start


def bare_render(package, path: str) -> float:
    """The same armatures and frames, Blender's render alone: a scene, a camera, H.264 out."""
    render = importlib.import_module(package.__name__ + ".operators.render")
    user = bpy.context.scene
    armatures = [render.role_object(user, role) for role in ("original", "reconstruction")]
    start, end = (int(f) for f in armatures[0].animation_data.action.frame_range)
    scene = bpy.data.scenes.new("Bare Render")
    camera = bpy.data.objects.new("Bare Camera", bpy.data.cameras.new("Bare Camera"))
    try:
        for obj in armatures:
            for part in [obj] + list(obj.children):
                scene.collection.objects.link(part)
        scene.collection.objects.link(camera)
        scene.camera = camera
        camera.data.type, camera.data.ortho_scale = 'ORTHO', 4.5
        camera.location, camera.rotation_euler = (0.75, -30.0, 1.0), (math.pi / 2, 0.0, 0.0)
        scene.render.engine = 'BLENDER_WORKBENCH'
        scene.render.resolution_x, scene.render.resolution_y = SIZE
        scene.render.resolution_percentage = 100
        scene.frame_start, scene.frame_end = start, end
        settings = scene.render.image_settings
        if hasattr(settings, "media_type"):
            settings.media_type = 'VIDEO'
        settings.file_format = 'FFMPEG'
        scene.render.ffmpeg.format, scene.render.ffmpeg.codec = 'MPEG4', 'H264'
        scene.render.filepath = path
        started = time.perf_counter()
        bpy.ops.render.render(animation=True, scene=scene.name)
        return time.perf_counter() - started
    finally:
        bpy.data.scenes.remove(scene)
        bpy.data.objects.remove(camera)


def main() -> int:
    sys.path.insert(0, str(REPO_ROOT / "scripts"))
    demo = load_demo_module()
    package = demo.import_working_tree()
    package.register()
    try:
        with tempfile.TemporaryDirectory(prefix="motion-tensor-bench-render-") as folder:
            folder = Path(folder)
            comparison_scene(package, folder)
            scene = bpy.context.scene
            n_frames = scene.frame_end - scene.frame_start + 1
            ours, bare = [], []
            for run in range(RUNS):
                ours.append(operator_render(package, str(folder / f"ours_{run}.mp4")))
                bare.append(bare_render(package, str(folder / f"bare_{run}_")))
            per_ours, per_bare = min(ours) / n_frames, min(bare) / n_frames
            ratio = per_ours / per_bare
            verdict = "ok" if ratio <= TARGET_RATIO else "SLOW"
            print(f"comparison video, {n_frames} frames at {SIZE[0]}x{SIZE[1]} (Workbench, H.264): "
                  f"{per_ours * 1000:.1f} ms per frame; bare render {per_bare * 1000:.1f} ms per frame; "
                  f"ratio {ratio:.2f} (target <= {TARGET_RATIO}) {verdict}")
            return 0 if ratio <= TARGET_RATIO else 1
    finally:
        package.unregister()


if __name__ == "__main__":
    load_demo_module().exit_after(main, remove=[HOME])  # Blender can hang at interpreter exit (tests/blender/conftest.py)
