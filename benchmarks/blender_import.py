"""Importing clips into Blender through ``bpy.ops.motion_tensor.import_clips``.

Targets (issue 12), each import into an empty scene:

- a 3000-frame, 31-joint clip (real HDM05 frames, written as BVH by the core)
  imports at least 5x faster through our operator than through Blender's own
  ``bpy.ops.import_anim.bvh`` on the same file, in quaternion mode like ours
  and in its default Euler mode, the faster of the two counting.  The three
  imports take turns within every repeat and the best run of each counts
  (other processes' load only ever adds time, and this machine's two cores
  are shared);
- all 29 grabHighR AMC clips import in at most 5 s;
- a 100 000-frame BVH (the same takes tiled, written by the core's exporter)
  imports with a peak of Python-side memory (tracemalloc: file text, parsed
  channels, the Motion, the bridge's temporaries) of at most 3x its key data,
  i.e. F-curves x frames x 8 bytes: one float32 (frame, value) pair per key,
  what the bridge hands to Blender.  Blender's own storage of those keys
  (a 72-byte BezTriple each, kept twice while the import's undo step holds
  its copy) is reported from the process's RSS; it is the same whoever
  imports the clip.

Our imports key every captured frame (Use Clip Frame Rate) and set the
scene's range, like the peer's ``update_scene_fps`` and
``update_scene_duration``; the default import into a 24 fps scene (every
captured frame keyed at its fractional time) is timed beside them.

Also printed: where the 3000-frame import's time goes (a cProfile run of the
operator: parsing, the armature, the key values, the F-curve writing and the
rest of the operator), writing the keys alone (:func:`bridge.write_action`,
what the synthesis sliders repeat), and with ``--profile`` the profile's
heaviest functions.  Last, that importing into a 24 fps scene costs a model
nothing (issue 25 §4): the 8 HDM05 clips of the Blender tests (2 actors x 2
styles x 2 takes, 120 Hz) built once from a default import and once with Use
Clip Frame Rate; printed are E_total at truncated ranks for both models and how
far apart their aligned motions are (E_mot of one tensor's cells against the
other's), beside what resampling the clips to 24 fps (the import before §4)
alone would cost.

The extension is built (``make extension``), installed into a temporary HOME
and enabled, as a user would have it.

Usage::

    python benchmarks/blender_import.py [--repeats 7] [--profile] [--large-frames 100000] [--model-only]
"""

from __future__ import annotations

import argparse
import cProfile
import gc
import io
import os
import shutil
import pstats
import subprocess
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
# Blender reads its user folders from HOME at import: install into a throw-away one.
HOME = os.environ["HOME"] = tempfile.mkdtemp(prefix="motion-tensor-bench-home-")

import bpy  # noqa: E402  (HOME must be set first)
import addon_utils  # noqa: E402
import numpy as np  # noqa: E402

EXTENSION_MODULE = "bl_ext.user_default.motion_tensor"
SPEEDUP_TARGET = 5.0
GRAB_HIGH_TARGET_S = 5.0
LONG_CLIP_FRAMES = 3000
LARGE_CLIP_FRAMES = 100_000
LARGE_MEMORY_TARGET = 3.0  # peak traced memory / key data
BEZTRIPLE_BYTES = 72  # sizeof(BezTriple): what Blender keeps per key
#: The Blender tests' model clips (tests/blender/model_clips.py), per style folder.
MODEL_CLIPS = {
    "grabHighR": ["HDM_bd_grabHighR_001_120.amc", "HDM_bd_grabHighR_002_120.amc",
                  "HDM_bk_grabHighR_005_120.amc", "HDM_bk_grabHighR_006_120.amc"],
    "depositFloorR": ["HDM_bd_depositFloorR_001_120.amc", "HDM_bd_depositFloorR_002_120.amc",
                      "HDM_bk_depositFloorR_007_120.amc", "HDM_bk_depositFloorR_008_120.amc"],
}
#: Truncations at which the two models' E_total are compared (the demo's and the README's).
MODEL_RANKS = ({"frame": 12, "dof": 16}, {"frame": 20, "dof": 26}, {"dof": 8})


def install_extension():
    """Build the Linux zip, install and enable it; the enabled package."""
    subprocess.run(["make", "-s", "extension"], cwd=REPO_ROOT, check=True, stdout=subprocess.DEVNULL)
    version = next(line.split('"')[1] for line in
                   (REPO_ROOT / "blender_manifest.toml").read_text().splitlines()
                   if line.startswith("version = "))
    zip_path = REPO_ROOT / "dist" / f"motion_tensor-{version}-linux_x64.zip"
    assert bpy.ops.extensions.package_install_files(
        filepath=str(zip_path), repo="user_default", enable_on_install=True) == {'FINISHED'}
    if not addon_utils.check(EXTENSION_MODULE)[1]:
        addon_utils.enable(EXTENSION_MODULE, default_set=True, handle_error=None)
    import importlib
    importlib.import_module(EXTENSION_MODULE + ".motion_tensor.formats")
    importlib.import_module(EXTENSION_MODULE + ".operators.bridge")
    return sys.modules[EXTENSION_MODULE]


def tiled_clip(core, data: Path, out_dir: Path, n_frames: int) -> Path:
    """``n_frames`` of HDM05 bd's grabHighR takes, each played back and forth, written as BVH."""
    folder = data / "hdm05" / "cut_amc" / "grabHighR"
    takes = core.formats.load_many(sorted(folder.glob("HDM_bd_*.amc")))
    take_index = np.concatenate([np.full(2 * t.n_frames, i) for i, t in enumerate(takes)])
    frame_index = np.concatenate([np.r_[np.arange(t.n_frames), np.arange(t.n_frames)[::-1]]
                                  for t in takes])
    tiled = np.arange(n_frames) % len(take_index)
    take_index, frame_index = take_index[tiled], frame_index[tiled]
    root_translation = np.empty((n_frames, 3))
    rotations = np.empty((n_frames,) + takes[0].rotations.shape[1:])
    for i, take in enumerate(takes):
        chosen = take_index == i
        root_translation[chosen] = take.root_translation[frame_index[chosen]]
        rotations[chosen] = take.rotations[frame_index[chosen]]
    name = f"grabHighR_{n_frames}"
    motion = takes[0].copy(root_translation=root_translation, rotations=rotations, name=name)
    path = out_dir / f"{name}.bvh"
    core.formats.bvh.save_bvh(motion, path)
    return path


def empty_scene() -> None:
    bpy.ops.wm.read_homefile(use_empty=True)
    for action in list(bpy.data.actions):
        bpy.data.actions.remove(action)


def interleaved_best(runs: dict, repeats: int) -> dict:
    """Best seconds of each run, the runs taking turns within every repeat, each into an empty scene."""
    times = {name: [] for name in runs}
    for _ in range(repeats):
        for name, run in runs.items():
            empty_scene()
            start = time.perf_counter()
            run()
            times[name].append(time.perf_counter() - start)
    return {name: min(t) for name, t in times.items()}


#: The import's phases and the function whose cumulative profile time each is; F-curve
#: writing is write_action's time without its key values.
PHASES = (("parse", "formats/bvh/read.py", "read_bvh"),
          ("armature", "operators/bridge/armature.py", "create_armature"),
          ("key values", "operators/bridge/clip_actions.py", "_curve_values"),
          ("F-curves", "operators/bridge/clip_actions.py", "write_action"))


def time_breakdown(run, show_top: bool) -> str:
    """One profiled run: milliseconds per phase of :data:`PHASES` and for the rest of the operator."""
    empty_scene()
    profile = cProfile.Profile()
    profile.runcall(run)
    stats = pstats.Stats(profile)
    total = max(entry[3] for entry in stats.stats.values())
    phase_ms = {}
    for phase, file_suffix, function in PHASES:
        phase_ms[phase] = 1000 * sum(entry[3] for (path, _, name), entry in stats.stats.items()
                                     if name == function and path.endswith(file_suffix))
    phase_ms["F-curves"] -= phase_ms["key values"]
    phase_ms["rest of the operator"] = 1000 * total - sum(phase_ms.values())
    text = ", ".join(f"{phase} {ms:.0f} ms ({ms / (10 * total):.0f} %)" for phase, ms in phase_ms.items())
    text = f"time breakdown of one profiled import ({1000 * total:.0f} ms): {text}"
    if show_top:
        out = io.StringIO()
        pstats.Stats(profile, stream=out).sort_stats("tottime").print_stats(15)
        text += "\n" + out.getvalue()
    return text


def resident_bytes(field: str) -> int:
    """``VmRSS`` or ``VmHWM`` (peak) of this process, in bytes."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith(field + ":"):
            return int(line.split()[1]) * 1024
    raise LookupError(field)


def large_import(core, bridge, data: Path, work: Path, n_frames: int) -> bool:
    """Import an ``n_frames`` BVH; print time, traced peak against the key data, RSS; target met?"""
    path = tiled_clip(core, data, work, n_frames)
    empty_scene()
    gc.collect()
    rss_before = resident_bytes("VmRSS")
    Path("/proc/self/clear_refs").write_text("5")  # restart the peak (VmHWM) from the current RSS
    tracemalloc.start()
    start = time.perf_counter()
    assert bpy.ops.motion_tensor.import_clips(filepath=str(path), use_clip_frame_rate=True) == {'FINISHED'}
    seconds = time.perf_counter() - start
    traced_peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    rss_peak = resident_bytes("VmHWM")
    gc.collect()
    rss_after = resident_bytes("VmRSS")
    action = bpy.context.scene.motion_tensor.clips[-1].action
    channels, _ = bridge.action_channels(action)
    n_keys = sum(len(fc.keyframe_points) for fc in channels.fcurves)
    assert n_keys == len(channels.fcurves) * n_frames
    key_bytes = 8 * n_keys
    mb = 1e6
    print(f"{n_frames}-frame BVH ({path.stat().st_size / mb:.0f} MB, {len(channels.fcurves)} F-curves, "
          f"key data {key_bytes / mb:.0f} MB): imported in {seconds:.1f} s; peak traced memory "
          f"{traced_peak / mb:.0f} MB = x{traced_peak / key_bytes:.2f} the key data "
          f"(target <= x{LARGE_MEMORY_TARGET:g}); RSS +{(rss_peak - rss_before) / mb:.0f} MB at the "
          f"peak, +{(rss_after - rss_before) / mb:.0f} MB kept (Blender's keys: "
          f"{BEZTRIPLE_BYTES * n_keys / mb:.0f} MB, and the undo step's copy of them)")

    motion = core.formats.load(path)
    obj = bpy.context.scene.motion_tensor.clips[-1].armature
    bpy.data.actions.remove(action)
    tracemalloc.start()
    bridge.write_action(obj, motion)
    write_peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    print(f"  of which bridge.write_action (the Motion already read): peak traced "
          f"{write_peak / mb:.1f} MB = x{write_peak / key_bytes:.3f} the key data")
    return traced_peak <= LARGE_MEMORY_TARGET * key_bytes


def built_model(extension, data: Path, use_clip_frame_rate: bool):
    """The model Build makes from :data:`MODEL_CLIPS` imported into an empty (24 fps) scene."""
    empty_scene()
    for style, names in MODEL_CLIPS.items():
        assert bpy.ops.motion_tensor.import_clips(
            directory=str(data / "hdm05" / "cut_amc" / style), files=[{"name": n} for n in names],
            use_clip_frame_rate=use_clip_frame_rate) == {'FINISHED'}
    assert bpy.ops.motion_tensor.build_model(match_scene_timing=False) == {'FINISHED'}
    return extension.operators.packed_model.scene_model(bpy.context.scene)


def model_rate_change(extension, data: Path) -> None:
    """Print E_total of the models built from a 24 fps import and from a clip-rate one."""
    e_mot, resample = extension.motion_tensor.e_mot, extension.motion_tensor.resample
    at_scene = built_model(extension, data, use_clip_frame_rate=False)
    at_clip = built_model(extension, data, use_clip_frame_rate=True)
    print(f"model of {sum(map(len, MODEL_CLIPS.values()))} HDM05 clips (120 Hz), built at "
          f"{at_clip.tensor.fps:g} fps from a 24 fps scene's import (default) | at 120 fps (Use Clip "
          f"Frame Rate): {at_scene.tensor.data.shape} | {at_clip.tensor.data.shape}")
    for ranks in MODEL_RANKS:
        text = " ".join(f"{m}={r}" for m, r in ranks.items())
        low, full = at_scene.truncate(ranks).e_total(), at_clip.truncate(ranks).e_total()
        print(f"  E_total at {text}: {low:.3f} | {full:.3f} deg ({100 * (low / full - 1):+.1f} %)")
    # compared at one length (a model of keys at 24 fps would have lost up to a 24th of a second)
    n_frames = at_clip.tensor.n_frames
    apart = np.array([e_mot(at_clip.tensor.motion(cell),
                            resample(at_scene.tensor.motion(cell), n_frames=n_frames))
                      for cell in np.ndindex(at_clip.tensor.observed.shape)])
    print(f"  aligned motions apart (E_mot of each cell against the other model's, at {n_frames} frames): "
          f"mean {apart.mean():.3f} deg, max {apart.max():.3f} deg")
    clips = extension.motion_tensor.formats.load_many(
        [data / "hdm05" / "cut_amc" / style / name for style, names in MODEL_CLIPS.items() for name in names])
    at_30 = [resample(clip, fps=30) for clip in clips]
    alone = np.array([e_mot(direct, resample(resample(clip, fps=24), n_frames=direct.n_frames))
                      for clip, direct in zip(clips, at_30)])
    print(f"  what keys resampled to 24 fps would cost (each clip 120 -> 24 -> 30 fps against 120 -> 30 fps, "
          f"no warping): mean {alone.mean():.3f} deg, max {alone.max():.3f} deg")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--profile", action="store_true", help="also print the heaviest functions")
    parser.add_argument("--large-frames", type=int, default=LARGE_CLIP_FRAMES)
    parser.add_argument("--model-only", action="store_true",
                        help="only the model built from a 24 fps import against a clip-rate one")
    args = parser.parse_args()
    data = Path(os.environ.get("MOTION_TENSOR_DATA", REPO_ROOT.parent / "shared" / "mocap"))
    if not (data / "MANIFEST.tsv").is_file():
        print(f"real clips not found at {data}: set MOTION_TENSOR_DATA")
        return 1
    extension = install_extension()
    if args.model_only:
        model_rate_change(extension, data)
        return 0
    core, bridge = extension.motion_tensor, extension.operators.bridge
    work = Path(tempfile.mkdtemp(prefix="motion-tensor-bench-"))
    long_path = tiled_clip(core, data, work, LONG_CLIP_FRAMES)
    motion = core.formats.load(long_path)
    print(f"clip: {long_path.name}, {motion.n_frames} frames x {motion.skeleton.n_joints} joints, "
          f"Blender {bpy.app.version_string}")

    def ours():
        assert bpy.ops.motion_tensor.import_clips(filepath=str(long_path), use_clip_frame_rate=True,
                                                  update_scene_duration=True) == {'FINISHED'}

    def ours_at_scene_rate():
        assert bpy.ops.motion_tensor.import_clips(filepath=str(long_path)) == {'FINISHED'}

    def peer(rotate_mode):
        def run():
            assert bpy.ops.import_anim.bvh(filepath=str(long_path), rotate_mode=rotate_mode,
                                           update_scene_fps=True, update_scene_duration=True) \
                == {'FINISHED'}
        return run

    seconds = interleaved_best({"ours": ours, "quaternion": peer('QUATERNION'),
                                   "euler": peer('NATIVE'), "scene rate": ours_at_scene_rate}, args.repeats)
    speedup = min(seconds["quaternion"], seconds["euler"]) / seconds["ours"]
    print(f"3000-frame BVH: motion_tensor.import_clips {seconds['ours']:.3f} s | import_anim.bvh "
          f"quaternion {seconds['quaternion']:.3f} s, native Euler {seconds['euler']:.3f} s | "
          f"speed-up x{speedup:.1f} against the faster peer (target >= x{SPEEDUP_TARGET:g}); "
          f"ours into a 24 fps scene (keys at their times) {seconds['scene rate']:.3f} s")
    print(time_breakdown(ours, args.profile))

    empty_scene()
    obj = bridge.create_armature(bpy.context, motion.skeleton, "keys")
    timings = []
    for _ in range(args.repeats):
        start = time.perf_counter()
        action = bridge.write_action(obj, motion)
        timings.append(time.perf_counter() - start)
        bpy.data.actions.remove(action)
    write_s = min(timings)
    short = motion[:120]
    action = bridge.write_action(obj, short)
    timings = []
    for _ in range(max(args.repeats, 10)):
        start = time.perf_counter()
        bridge.write_action(obj, short, action=action)
        timings.append(time.perf_counter() - start)
    rewrite_s = min(timings)
    n_keys = (3 + 4 * motion.skeleton.n_joints) * motion.n_frames
    print(f"bridge.write_action: {n_keys} keys in {write_s * 1000:.1f} ms "
          f"({n_keys / write_s / 1e6:.1f} M keys/s); rewriting 120 frames in place "
          f"{rewrite_s * 1000:.2f} ms")

    grab_high = sorted((data / "hdm05" / "cut_amc" / "grabHighR").glob("*.amc"))

    def import_grab_high():
        assert bpy.ops.motion_tensor.import_clips(
            directory=str(grab_high[0].parent), files=[{"name": p.name} for p in grab_high],
            use_clip_frame_rate=True) == {'FINISHED'}
        assert len(bpy.context.scene.motion_tensor.clips) == len(grab_high)

    grab_high_s = interleaved_best({"grab_high": import_grab_high}, args.repeats)["grab_high"]
    print(f"all {len(grab_high)} grabHighR clips: {grab_high_s:.2f} s (target <= {GRAB_HIGH_TARGET_S:g} s)")

    large_ok = large_import(core, bridge, data, work, args.large_frames)
    model_rate_change(extension, data)

    ok = speedup >= SPEEDUP_TARGET and grab_high_s <= GRAB_HIGH_TARGET_S and large_ok
    print("targets met" if ok else "TARGET MISSED")
    addon_utils.disable(EXTENSION_MODULE, default_set=True, handle_error=None)
    return 0 if ok else 1


if __name__ == "__main__":
    status = main()
    sys.stdout.flush()
    shutil.rmtree(HOME, ignore_errors=True)  # os._exit skips every clean-up
    os._exit(status)  # Blender's module hangs at interpreter exit otherwise
