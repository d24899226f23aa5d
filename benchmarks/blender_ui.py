"""The model UI's speed in Blender (bpy module): slider -> Action rewrite, Build, HOSVD next to the UI.

Targets:

* issue 7: moving a slider rewrites the Action of a 60-120-frame, 31-bone
  motion through the property's update callback in <= 30 ms;
* issue 7: ``motion_tensor.build_model`` on the demo tensor (style
  {grabHighR, depositFloorR} x 5 actors x 3 repetitions of HDM05) in <= 10 s;
* issue 12: the 5-mode 64 x 119 x 5 x 2 x 3 demo model's HOSVD in <= 15 ms
  right after a live-slider update (Blender's numpy work and ours share one
  BLAS thread pool, so neither waits for the other's spinning threads).
* issue 16: the synthesis' estimated error (leave-one-out, per frame) follows
  the slider: its share of a slider change (curve, F-curve rewrite, panel
  summary) <= 1 ms; the leave-one-out errors it sums, computed once per
  model, are timed too.
* issue 21 §5: the synthesis' quality line (motion_quality of the keyed motion, the clips' figures
  cached per model) follows the slider: its share of a slider change <= 1 ms; the clips' figures,
  computed once per model, are timed too.
* issue 14: with Live on and a retarget target (Rigify's human metarig), the
  rewrite of the target's Action for a 64-frame synthesis (retarget, foot
  fix with the model's blended contacts, keys) in <= 15 ms.

* issue 27: on the tests' model (grab/deposit, 2 actors x 2 styles x 2 takes, a 76-frame blend at
  the scene's rate), the median of a slider sweep <= 8 ms without a retarget target, <= 15 ms with
  the metarig (Fix Feet on), <= 50 ms with a generated Rigify rig (its DEF bones follow), each split
  stop by stop; Retarget of the blend onto the generated rig <= 1.0 s (``--sliders`` runs only this).
* issue 25 §5: the slider path from the property's update callback to the keyed Actions in about
  half the distinct functions it called before the house (59), no call climbing back up a layer
  (``--calls`` prints the count per retarget target, ``--calls --verbose`` the functions, the core's too; a count,
  not a time, so the same on every machine).

Peers measured in the same run: for the slider, writing the same motion
into a new Action (the bridge's full path) and keying it with Blender's
``keyframe_insert``; for Build, the core alone (``build_tensor`` +
``MotionModel`` on the same clips read from their files); for the HOSVD,
the same HOSVD with no slider update between calls; for the live retarget,
the slider's own rewrite of the synthesis target (the same slider, no
retarget target) and the live retarget without the foot fix; for issue 27, the sweep without a
retarget target beside each sweep with one, and for Retarget onto a generated rig, evaluating the
rig once per frame with the same keys (the least a per-frame solve costs: the one it replaced took
several depsgraph updates per frame, 4.8-12.4 s for this blend).

Run: ``.venv/bin/python benchmarks/blender_ui.py`` (needs the real clips in
``MOTION_TENSOR_DATA``, default ``../shared/mocap``).
"""

from __future__ import annotations

import importlib
import importlib.util
import os
import sys
import tempfile
import time

# Extensions and preferences must not touch the real user's folders.
HOME = os.environ["HOME"] = tempfile.mkdtemp(prefix="motion-tensor-bench-home-")

import bpy  # noqa: E402
import numpy as np  # noqa: E402
from common import REPO_ROOT, data_dir, load_demo_module  # noqa: E402  (this checkout's core on the path)

from motion_tensor import hosvd, load_model  # noqa: E402  (the public core, from the repository root)
from motion_tensor.stopwatch import run_times  # noqa: E402

DATA = data_dir()
SLIDER_TARGET_S = 0.030
BUILD_TARGET_S = 10.0
HOSVD_TARGET_S = 0.015
HOSVD_SHAPE = (64, 119, 5, 2, 3)
RETARGET_TARGET_S = 0.015
ESTIMATE_TARGET_S = 0.001
QUALITY_TARGET_S = 0.001
RETARGET_FRAMES = 64
SWEEP_TARGETS_S = {"no retarget target": 0.008, "metarig, Fix Feet on": 0.015,
                   "generated Rigify rig (FK)": 0.050, "generated Rigify rig (IK)": 0.050}
RIGIFY_RETARGET_TARGET_S = 1.0
#: What issue 27 measured before (same model, bpy 4.5): a generated rig did not follow the sliders.
ISSUE_27_BEFORE = {"no retarget target": "11.4 ms", "metarig, Fix Feet on": "35 ms",
                   "generated Rigify rig (FK)": "no live keys", "generated Rigify rig (IK)": "no IK keys",
                   "Retarget": "12.4 s"}
#: The slider path's stops: stop -> the functions timed as it, "module below the package:attribute" (a
#: module's own name for what it imports).  Nested ones (the timing blend inside the synthesis) are
#: subtracted from their caller in the report.
STOPS = {
    "synthesis": ["motion_tensor.tensor.model:MotionModel.synthesize"],
    "timing blend": ["motion_tensor.tensor.model:blended_timing", "motion_tensor.tensor.model:retime"],
    "scene-rate resampling": ["operators.work.synthesis:at_rate"],
    "source frames": ["operators.work.synthesis:source_frames"],
    "key writing": ["operators.work.synthesis:write_action"],
    "estimated error": ["operators.work.synthesis:show_estimated_error"],
    "quality line": ["operators.work.synthesis:show_quality"],
    "contacts": ["operators.retarget.transfer:synthesis_contacts"],
    "bone map, rig skeleton": ["operators.retarget.transfer:_live_rig"],
    "retarget": ["operators.retarget.transfer:retarget"],
    "feet": ["operators.retarget.transfer:" + name for name in ("find_floor", "floor_on_target", "feet_on_floor")],
    "keying the target": ["operators.retarget.transfer:key_retarget"],
}
NESTED = {"synthesis": ("timing blend",)}


def median_time(function, repeats: int) -> tuple[float, float, float]:
    """Median and worst wall time, and median CPU time of this process, after a warm-up call (the
    machine is shared: other processes stretch wall times, CPU time shows what the code itself costs)."""
    times, cpu = run_times(function, repeats)
    return float(np.median(times)), float(np.max(times)), float(np.median(cpu))


def bench_build(package, paths) -> float:
    core_main = importlib.import_module(package.__name__ + ".motion_tensor.__main__")
    tensor_module = importlib.import_module(package.__name__ + ".motion_tensor.tensor")
    model_module = importlib.import_module(package.__name__ + ".motion_tensor.tensor.model")
    bpy.ops.wm.read_homefile(use_empty=True)
    demo = load_demo_module()
    demo._import_real_clips(bpy, paths)
    start = time.perf_counter()
    bpy.ops.motion_tensor.build_model()
    operator = time.perf_counter() - start
    start = time.perf_counter()
    model_module.MotionModel(tensor_module.build_tensor(core_main.load_many(paths)))
    core = time.perf_counter() - start
    shape = bpy.context.scene.motion_tensor.tensor_shape
    verdict = "ok" if operator <= BUILD_TARGET_S else "SLOW"
    print(f"build_model, {len(paths)} clips -> {shape}: {operator:.2f} s (target <= {BUILD_TARGET_S:.0f} s, "
          f"{verdict}); core alone from files {core:.2f} s, ratio {operator / core:.2f}")
    return operator


def style_slider(settings):
    return next(w for w in settings.weights if w.mode == "style")


def bench_hosvd_after_slider() -> float:
    """Median time of the demo model's HOSVD right after a live-slider update; the same HOSVD alone."""
    settings = bpy.context.scene.motion_tensor
    settings.n_frames = HOSVD_SHAPE[0]
    bpy.ops.motion_tensor.build_model()
    # the model as a user gets it out of Blender: saved by the operator, read by the core
    path = os.path.join(tempfile.mkdtemp(prefix="motion-tensor-bench-"), "demo_model.npz")
    bpy.ops.motion_tensor.save_model(filepath=path)
    data = load_model(path).tensor.data
    assert data.shape == HOSVD_SHAPE, data.shape
    settings.live = True
    slider = style_slider(settings)
    values = iter(np.linspace(-0.5, 1.5, 10_000))
    after_slider = []

    def slider_then_hosvd():
        slider.weight = next(values)
        start = time.perf_counter()
        hosvd(data)
        after_slider.append(time.perf_counter() - start)

    run_times(slider_then_hosvd, 50)
    after = float(np.median(after_slider[1:]))  # the first call was run_times' warm-up
    alone, _, alone_cpu = median_time(lambda: hosvd(data), 50)
    settings.live = False
    verdict = "ok" if after <= HOSVD_TARGET_S else "SLOW"
    print(f"HOSVD of the demo model {data.shape} right after a live-slider update: median "
          f"{1000 * after:.1f} ms (target <= {1000 * HOSVD_TARGET_S:.0f} ms, {verdict}); alone "
          f"{1000 * alone:.1f} ms (CPU {1000 * alone_cpu:.1f} ms), ratio {after / alone:.2f}")
    return after


def bench_live_retarget(package) -> float:
    """Median time the live path spends keying the retarget target per slider change (64 frames)."""
    import addon_utils
    names = package.operators.names
    scene = bpy.context.scene
    settings = scene.motion_tensor
    settings.n_frames = RETARGET_FRAMES
    blend_timing = settings.blend_timing
    settings.blend_timing = False  # a blended timing has its own length: the target is for 64 frames
    bpy.ops.motion_tensor.build_model()
    synthesis_target = settings.target
    addon_utils.enable("rigify", default_set=True)
    bpy.ops.object.armature_human_metarig_add()
    rig = bpy.context.object
    bpy.ops.motion_tensor.retarget(source=synthesis_target.name, target=rig.name)
    slider = style_slider(settings)
    values = iter(np.linspace(-0.5, 1.5, 10_000))
    live = importlib.import_module(package.__name__ + ".operators.work.live")
    follow = live.follow
    spent, spent_cpu = [], []

    def timed_follow(scene_, synthesis):
        assert synthesis.motion.n_frames == RETARGET_FRAMES, synthesis.motion.n_frames
        start, start_cpu = time.perf_counter(), time.process_time()
        follow(scene_, synthesis)
        spent.append(time.perf_counter() - start)
        spent_cpu.append(time.process_time() - start_cpu)

    def move_slider():
        slider.weight = next(values)

    settings.live = True
    live.follow = timed_follow
    try:
        with_rig, _, _ = median_time(move_slider, 50)
        assert rig.animation_data.action.get(names.LIVE_RETARGET_PROPERTY) == rig.name
        keyed, keyed_cpu = float(np.median(spent[1:])), float(np.median(spent_cpu[1:]))
        settings.retarget.fix_feet = False
        spent.clear()
        spent_cpu.clear()
        median_time(move_slider, 50)
        unfixed, unfixed_cpu = float(np.median(spent[1:])), float(np.median(spent_cpu[1:]))
        settings.retarget.fix_feet = True
        settings.retarget.target = None
        alone, _, _ = median_time(move_slider, 50)
    finally:
        live.follow = follow
        settings.live = False
        settings.blend_timing = blend_timing
    verdict = "ok" if keyed <= RETARGET_TARGET_S else "SLOW"
    print(f"live retarget onto the metarig ({len(rig.data.bones)} bones), {RETARGET_FRAMES} frames: median "
          f"{1000 * keyed:.1f} ms per slider change, CPU {1000 * keyed_cpu:.1f} ms (target <= "
          f"{1000 * RETARGET_TARGET_S:.0f} ms, {verdict}); without the foot fix {1000 * unfixed:.1f} ms, CPU "
          f"{1000 * unfixed_cpu:.1f} ms; the whole slider change {1000 * with_rig:.1f} ms vs "
          f"{1000 * alone:.1f} ms without a retarget target")
    return keyed


def bench_slider(package, n_frames: int) -> float:
    """Median time of one slider change with Live on, for a model of ``n_frames`` frames."""
    store = package.operators.packed_model
    synthesis = importlib.import_module(package.__name__ + ".operators.work.synthesis")
    bridge = package.operators.bridge
    scene = bpy.context.scene
    settings = scene.motion_tensor
    settings.n_frames = n_frames
    bpy.ops.motion_tensor.build_model()
    n_frames = store.scene_model(scene).tensor.n_frames
    settings.live = True
    target = settings.target
    live_action = target.animation_data.action
    slider = style_slider(settings)
    values = iter(np.linspace(-0.5, 1.5, 10_000))

    def move_slider():
        slider.weight = next(values)

    show_estimate = synthesis.show_estimated_error
    estimate_times = []

    def timed_estimate(*args):
        start = time.perf_counter()
        curve = show_estimate(*args)
        estimate_times.append(time.perf_counter() - start)
        return curve

    show_quality = synthesis.show_quality
    quality_times, quality_cpu = [], []

    def timed_quality(*args):
        start, start_cpu = time.perf_counter(), time.process_time()
        show_quality(*args)
        quality_times.append(time.perf_counter() - start)
        quality_cpu.append(time.process_time() - start_cpu)

    synthesis.show_estimated_error = timed_estimate
    synthesis.show_quality = timed_quality
    try:
        median, worst, cpu = median_time(move_slider, 100)  # the warm-up truncates and caches the model
    finally:
        synthesis.show_estimated_error = show_estimate
        synthesis.show_quality = show_quality
    estimate = float(np.median(estimate_times[1:]))
    quality, quality_cpu = float(np.median(quality_times[1:])), float(np.median(quality_cpu[1:]))
    measured_for = settings.clips_quality_of
    start = time.perf_counter()
    synthesis.clips_quality(scene, measured_for)  # measured again
    clips_quality = time.perf_counter() - start
    assert target.animation_data.action == live_action, "the slider replaced the Action instead of rewriting it"
    model = store.working_model(scene)
    store._leave_one_out.clear()
    start = time.perf_counter()
    store.leave_one_out_errors(scene, model)
    leave_one_out = time.perf_counter() - start
    n_bones = len(target.data.bones)
    motion = model.synthesize(synthesis.weights_of(scene, model), skeleton=model.tensor.reference_skeleton)

    def new_action():
        action = bridge.write_action(target, motion, name="bench new action")
        bpy.data.actions.remove(action)

    new_median, _, _ = median_time(new_action, 10)

    def keyframe_insert():
        action = bridge.write_action(target, motion, name="bench keyframe_insert")
        basis = {(fc.data_path, fc.array_index): [k.co[1] for k in fc.keyframe_points]
                 for fc in bridge.action_channels(action)[0].fcurves}
        bpy.data.actions.remove(action)
        before = set(bpy.data.actions)
        target.animation_data.action = None
        for frame in range(n_frames):
            for (path, index), values_ in basis.items():
                bone = target.path_resolve(path.rsplit(".", 1)[0])
                prop = path.rsplit(".", 1)[1]
                getattr(bone, prop)[index] = values_[frame]
                bone.keyframe_insert(prop, index=index, frame=frame + 1)
        target.animation_data.action = live_action
        for inserted in set(bpy.data.actions) - before:
            bpy.data.actions.remove(inserted)

    insert_median, _, _ = median_time(keyframe_insert, 1)
    settings.live = False
    verdict = "ok" if median <= SLIDER_TARGET_S else "SLOW"
    print(f"slider -> Action, {n_frames} frames x {n_bones} bones: median {1000 * median:.1f} ms, "
          f"max {1000 * worst:.1f} ms, CPU {1000 * cpu:.1f} ms (target <= {1000 * SLIDER_TARGET_S:.0f} ms, {verdict}); "
          f"new Action {1000 * new_median:.1f} ms (x{new_median / median:.1f}), "
          f"keyframe_insert {1000 * insert_median:.0f} ms (x{insert_median / median:.0f})")
    verdict = "ok" if estimate <= ESTIMATE_TARGET_S else "SLOW"
    print(f"  of it the estimated error (curve, F-curve rewrite, summary): median {1000 * estimate:.2f} ms, "
          f"{100 * estimate / median:.0f} % of the change (target <= {1000 * ESTIMATE_TARGET_S:.0f} ms, {verdict}); the model's leave-one-out errors, once: "
          f"{1000 * leave_one_out:.0f} ms")
    verdict = "ok" if quality <= QUALITY_TARGET_S else "SLOW"
    print(f"  of it the quality line (motion_quality of the target, stored): median {1000 * quality:.2f} ms, "
          f"CPU {1000 * quality_cpu:.2f} ms, {100 * quality / median:.0f} % of the change (target <= {1000 * QUALITY_TARGET_S:.0f} ms, {verdict}); "
          f"the clips' figures ({int(store.scene_model(scene).tensor.observed.sum())} cells), once: "
          f"{1000 * clips_quality:.0f} ms")
    return median, max(estimate, quality)


class StopWatches:
    """Wraps the :data:`STOPS` while in use; ``changes`` holds each slider change's seconds per stop."""

    def __init__(self, package):
        self.package, self.changes, self._wrapped = package, [], []

    def __enter__(self):
        for stop, module_name, attribute in ((stop, *where.split(":")) for stop, timed in STOPS.items()
                                             for where in timed):
            owner = importlib.import_module(f"{self.package.__name__}.{module_name}")
            *classes, name = attribute.split(".")
            for class_name in classes:
                owner = getattr(owner, class_name)
            original = getattr(owner, name)
            self._wrapped.append((owner, name, original))
            setattr(owner, name, self._timed(original, stop))
        return self

    def __exit__(self, *exc):
        for owner, name, original in reversed(self._wrapped):
            setattr(owner, name, original)
        self._wrapped.clear()

    def _timed(self, function, stop):
        def timed(*args, **keywords):
            start = time.perf_counter()
            try:
                return function(*args, **keywords)
            finally:
                if self.changes:
                    self.changes[-1][stop] = self.changes[-1].get(stop, 0.0) + time.perf_counter() - start
        return timed

    def change(self, move) -> float:
        self.changes.append({})
        start = time.perf_counter()
        move()
        self.changes[-1]["total"] = time.perf_counter() - start
        return self.changes[-1]["total"]

    def medians(self) -> dict:
        stops = {stop for change in self.changes for stop in change}
        out = {stop: float(np.median([c.get(stop, 0.0) for c in self.changes[1:]])) for stop in stops}
        for outer, inner in NESTED.items():
            if outer in out:
                out[outer] -= sum(out.get(stop, 0.0) for stop in inner)
        return out


def import_model_clips(package) -> None:
    """The tests' 8 HDM05 clips (tests/blender/model_clips.py), every captured frame keyed."""
    spec = importlib.util.spec_from_file_location("model_clips", REPO_ROOT / "tests" / "blender" / "model_clips.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    module.import_clips(DATA)


def sweep(package, label: str, repeats: int = 60) -> tuple[float, dict]:
    """Median slider change (Live on) and its stops' medians, moving the first style slider."""
    settings = bpy.context.scene.motion_tensor
    slider = style_slider(settings)
    values = iter(np.linspace(0.0, 1.0, repeats + 1))
    watches = StopWatches(package)
    with watches:
        for _ in range(repeats + 1):  # the first change warms the caches (a new rig's relation)
            watches.change(lambda: setattr(slider, "weight", next(values)))
    stops = watches.medians()
    total = stops.pop("total")
    return total, stops


def rig_directions(rig, bones, frames) -> np.ndarray:
    out = []
    for frame in frames:
        bpy.context.scene.frame_set(frame)
        out.append([np.array(rig.pose.bones[b].tail - rig.pose.bones[b].head) for b in bones])
    out = np.array(out)
    return out / np.linalg.norm(out, axis=-1, keepdims=True)


def real_rigs_scene(package):
    """The tests' model built, Live on at an even style blend, Rigify's human metarig and a rig generated
    from it: ``(synthesis target, metarig, generated rig)``."""
    import addon_utils
    bpy.ops.wm.read_homefile(use_empty=True)
    import_model_clips(package)
    bpy.ops.motion_tensor.build_model()
    settings = bpy.context.scene.motion_tensor
    settings.live = True
    style = [w for w in settings.weights if w.mode == "style"]
    style[0].weight, style[1].weight = 0.5, 0.5
    addon_utils.enable("rigify", default_set=True)
    bpy.ops.object.armature_human_metarig_add()
    metarig = bpy.context.object
    bpy.ops.pose.rigify_generate()
    generated = next(o for o in bpy.data.objects if o.type == 'ARMATURE' and o.data.get("rig_id"))
    return settings.target, metarig, generated


def bench_sliders_on_real_rigs(package) -> bool:
    """Issue 27: slider sweeps without a retarget target, with the metarig and a generated Rigify rig,
    stop by stop; Retarget of the blend onto the generated rig beside evaluating the rig per frame."""
    names = package.operators.names
    source, metarig, generated = real_rigs_scene(package)
    scene = bpy.context.scene
    settings = scene.motion_tensor
    n_frames = source.animation_data.action.frame_range[1] - source.animation_data.action.frame_range[0] + 1
    results, met = {}, True
    for label in SWEEP_TARGETS_S:
        settings.retarget.target = None
        if label != "no retarget target":
            rig = metarig if label.startswith("metarig") else generated
            ik = label.endswith("(IK)")
            start = time.perf_counter()
            bpy.ops.motion_tensor.retarget(source=source.name, target=rig.name, fix_feet=True, rigify_ik=ik)
            seconds = time.perf_counter() - start
            if rig == generated:
                results[f"Retarget onto the generated rig{' (IK)' if ik else ''}"] = seconds
        results[label] = sweep(package, label)
        if label != "no retarget target":
            assert rig.animation_data.action.get(names.LIVE_RETARGET_PROPERTY) == rig.name, label
    alone = results["no retarget target"][0]
    print(f"issue 27: slider sweeps on the tests' model ({int(n_frames)} frames at {scene.render.fps} fps), "
          "median per change:")
    for label, target in SWEEP_TARGETS_S.items():
        total, stops = results[label]
        verdict = "ok" if total <= target else "SLOW"
        met &= total <= target
        split = ", ".join(f"{stop} {1000 * t:.2f}" for stop, t in sorted(stops.items(), key=lambda x: -x[1])
                          if t >= 5e-5)
        print(f"  {label}: {1000 * total:.1f} ms (target <= {1000 * target:.0f} ms, {verdict}; issue 27 measured "
              f"{ISSUE_27_BEFORE[label]}; x{total / alone:.2f} the sweep without a target) = {split}, other "
              f"{1000 * (total - sum(stops.values())):.2f} ms")
    # Retarget onto the generated rig, and the DEF bones it keys against evaluating them frame by frame
    bpy.ops.motion_tensor.retarget(source=source.name, target=generated.name, fix_feet=True)
    settings.live = False
    start = time.perf_counter()
    bpy.ops.motion_tensor.retarget(source=source.name, target=generated.name, fix_feet=True)
    again = time.perf_counter() - start
    first = results["Retarget onto the generated rig"]
    action = generated.animation_data.action
    frames = range(int(action.frame_range[0]), int(action.frame_range[1]) + 1)
    start = time.perf_counter()
    rig_directions(generated, ["DEF-thigh.L"], frames)
    per_frame = time.perf_counter() - start
    verdict = "ok" if first <= RIGIFY_RETARGET_TARGET_S else "SLOW"
    met &= first <= RIGIFY_RETARGET_TARGET_S
    print(f"Retarget of the {len(frames)}-frame blend onto the generated rig ({len(generated.data.bones)} bones): "
          f"{first:.2f} s the first time (the rig's relation found), {again:.2f} s again, IK "
          f"{results['Retarget onto the generated rig (IK)']:.2f} s (target <= {RIGIFY_RETARGET_TARGET_S:.1f} s, "
          f"{verdict}; issue 27 measured {ISSUE_27_BEFORE['Retarget']}); evaluating the rig once per frame "
          f"{per_frame:.2f} s (x{per_frame / again:.1f})")
    return met


#: The slider path's layers, highest first (paths below the package): a call into a higher layer
#: than its caller's climbs back up.
LAYERS = ("operators/state.py", "operators/work/live.py", "operators/work/", "operators/retarget/",
          "operators/bridge/", "operators/", "motion_tensor/")


def layer(path: str) -> int:
    """Index of ``path``'s layer in :data:`LAYERS` (0: the top)."""
    return next(i for i, prefix in enumerate(LAYERS) if path.startswith(prefix))


class CallTrace:
    """``sys.setprofile`` over one slider change: the project's functions called (comprehensions and
    generator expressions belong to the function they are written in) and which called which."""

    def __init__(self, package):
        self.prefix = package.__name__ + "."
        self.root = os.path.dirname(os.path.realpath(package.__file__))
        self.calls: dict[tuple[str, str], int] = {}
        self.edges: set[tuple[tuple[str, str], tuple[str, str]]] = set()

    def _function(self, frame) -> tuple[str, str] | None:
        """``(path below the package, qualified name)`` of the project function ``frame`` runs, or None."""
        if not frame.f_globals.get("__name__", "").startswith(self.prefix):
            return None
        code = frame.f_code
        while code.co_name.startswith("<") and code.co_name != "<lambda>" and frame.f_back is not None:
            frame, code = frame.f_back, frame.f_back.f_code  # a comprehension runs in its function
        path = os.path.relpath(os.path.realpath(frame.f_globals["__file__"]), self.root)
        return path, code.co_qualname

    def _profile(self, frame, event, _arg) -> None:
        if event != "call" or frame.f_code.co_name.startswith("<") and frame.f_code.co_name != "<lambda>":
            return
        callee = self._function(frame)
        if callee is None:
            return
        self.calls[callee] = self.calls.get(callee, 0) + 1
        caller = frame.f_back
        while caller is not None and self._function(caller) is None:
            caller = caller.f_back
        if caller is not None:
            self.edges.add((self._function(caller), callee))

    def run(self, move) -> None:
        sys.setprofile(self._profile)
        try:
            move()
        finally:
            sys.setprofile(None)

    def climbs(self) -> list[tuple[tuple[str, str], tuple[str, str]]]:
        """The calls from a lower layer into a higher one."""
        return sorted((a, b) for a, b in self.edges if layer(b[0]) < layer(a[0]))


def count_calls(package) -> None:
    """Issue 25 §5: the distinct project functions (and their files) one slider change calls, from the
    property's update callback to the keyed Actions, without a retarget target, with the metarig and
    with a generated Rigify rig (FK); and the calls that climb back up a layer (:data:`LAYERS`)."""
    source, metarig, generated = real_rigs_scene(package)
    settings = bpy.context.scene.motion_tensor
    slider = style_slider(settings)
    values = iter(np.linspace(0.3, 0.7, 100))
    verbose = "--verbose" in sys.argv
    for label, rig in (("no retarget target", None), ("metarig", metarig), ("generated Rigify rig (FK)", generated)):
        settings.retarget.target = None
        if rig is not None:
            bpy.ops.motion_tensor.retarget(source=source.name, target=rig.name, fix_feet=True, rigify_ik=False)
        for _ in range(2):  # warm: caches filled, a new rig's relation found
            slider.weight = next(values)
        trace = CallTrace(package)
        trace.run(lambda: setattr(slider, "weight", next(values)))
        blender = {f for f in trace.calls if not f[0].startswith("motion_tensor/")}
        core = set(trace.calls) - blender
        climbs = trace.climbs()
        print(f"slider change, {label}: {len(blender)} distinct functions in {len({p for p, _ in blender})} files "
              f"of the Blender layer, {len(core)} in {len({p for p, _ in core})} files of the core; "
              f"{len(climbs)} calls climb back up")
        for (caller, name), (callee, callee_name) in climbs:
            print(f"    climbs: {caller}:{name} -> {callee}:{callee_name}")
        if verbose:
            for path, name in sorted(trace.calls):
                print(f"    {path}:{name} x{trace.calls[path, name]}")


def main() -> int:
    demo = load_demo_module()
    package = demo.import_working_tree()
    package.register()
    try:
        if "--calls" in sys.argv:
            count_calls(package)
            return 0
        if "--sliders" in sys.argv:
            return 0 if bench_sliders_on_real_rigs(package) else 1
        core_main = importlib.import_module(package.__name__ + ".motion_tensor.__main__")
        paths = core_main.demo_clip_paths(DATA)
        if not paths:
            print(f"benchmarks/blender_ui.py needs the HDM05 demo clips under {DATA}")
            return 1
        build = bench_build(package, paths)
        sliders, estimates = zip(*[bench_slider(package, n) for n in (0, 120)])
        after_slider = bench_hosvd_after_slider()
        live_retarget = bench_live_retarget(package)
        real_rigs = bench_sliders_on_real_rigs(package)
    finally:
        package.unregister()
    met = build <= BUILD_TARGET_S and max(sliders) <= SLIDER_TARGET_S and after_slider <= HOSVD_TARGET_S \
        and live_retarget <= RETARGET_TARGET_S and real_rigs and max(estimates) <= min(ESTIMATE_TARGET_S, QUALITY_TARGET_S)
    return 0 if met else 1


if __name__ == "__main__":
    load_demo_module().exit_after(main, remove=[HOME])  # Blender hangs at exit while classes are registered
