"""Speed of the tensor model: HOSVD alone, next to other numpy work, against tensorly; synthesis.

Targets:

- issue 12: HOSVD of the 95 x 119 x 4 x 3 x 2 tensor (b) right after a numpy
  300 x 300 matmul at most 1.3x as slow as (a) alone, and (c) interleaved
  call by call with tensorly's ``tucker(init="svd", n_iter_max=0)`` (the same
  truncation-free N-mode SVD) at least 8x faster than it;
- issue 5: HOSVD alone in at most 10 ms; reconstructing one motion
  (``MotionModel.reconstruct``, a Motion out) in at most 0.5 ms; synthesising
  one motion (two modes blended, the third at its mean) in at most 1 ms;
- issue 21 (``--build``): building a 30-clip model (``build_tensor`` +
  ``MotionModel``, what Build does) at most 1.2x as long as before issue 21.

The tensor is the synthetic clip set (``motion_tensor.synthetic``): 95 frames,
119 quaternion DOFs, 4 actors x 3 styles x 2 takes.  BLAS runs with the
libraries' own thread count unless ``--threads`` sets one (before numpy
loads): the point of (b) and (c) is how the model behaves in a process where
other numpy code, with its own BLAS threads, runs before and between its
calls.  Medians of wall-clock time are printed (and of CPU time, which is
what a call costs when it has its cores).

``--build`` times the build instead, on the shared HDM05 clips: per model
(grabHighR + depositFloorR, hopBothLegs1hops + throwBasketball,
hopBothLegs1hops + jogLeftCircle4StepsRstart; the first 3 takes of each of the
5 actors, ``takes="all"``, the one missing cell of the last two imputed: 30
cells) three builds, called in turn round after round so that they share the
machine's load:

- *today*: this checkout's defaults;
- *switches off*: this checkout with the issue-21 stages that have a switch
  off (``repair_glitches=False, references="one"``); the sign and twist
  consistency and the time-map resampling have none, so they are in both;
- *before 21*: the core at ``--peer`` (default 11c5df7, the commit before
  issue 21's first), extracted with ``git archive`` into a temporary folder
  and imported beside this checkout's as a package of its own, its clips read
  by its own ``load_many``, with its defaults: the peer the issue's "may grow
  by at most 20 %" is about.

The ratio is of median process CPU seconds (BLAS on one thread unless
``--threads`` says otherwise: on a shared machine the wall clock includes
waiting for a core); wall medians are printed beside.  Then, per model, what
today's build spends in each stage (medians over the rounds): glitch repair,
the warping (features, DTW, time maps, resampling along them), sign and twist
consistency, imputation and the decomposition.

Measured (9 rounds, shared machine; today / before 21, per-round range; / switches off):
grabHighR + depositFloorR 1.25x (1.19-1.27), 1.19x; hopBothLegs1hops + throwBasketball
2.92x (2.85-3.15), 2.61x; hopBothLegs1hops + jogLeftCircle4StepsRstart 1.41x (1.33-1.44), 1.29x
(the first run, before the vectorised signs, repair, quat_apply, facing and resampling: 1.42x,
3.55x, 1.66x).  With the lazily scored twist trials and the repair's windowed kinematics (5 rounds):
1.19x (1.16-1.23), 2.67x (2.50-2.78), 1.32x (1.20-1.37).  With the repair's sign continuity over the
frames it changed and clean clips passed at one step pass (5 rounds): 1.13x (1.08-1.17), 2.43x
(2.37-2.51), 1.33x (1.29-1.33); grab+deposit's glitch repair 0.045 -> 0.039 s.  With the imputation's
EM on the cells' Gram matrix (two runs of 5 rounds): 1.13-1.14x, 2.20-2.33x, 1.19x (1.18-1.20) and
1.21x (1.01-1.25): hop+jog's imputation 0.028 -> 0.002 s; what it still spends over the switches off
(+0.04 s) is its references of their own: warping (+0.02 s: slerping every 120 Hz frame of the
longer reference, of which the 30 Hz cells keep one in four; DTW against it), signs and the rest.
hopBothLegs1hops + throwBasketball's excess is the glitch repair of its throwBasketball takes
(0.28 s of 0.66: ten clips with glitches, 10-90 ms each) and its references of their own
(103 frames instead of 21: warping, signs, imputation and the rest +0.03 s each); with the
switches off the build still keeps the sign and twist stage (0.03 s) that has no switch.
With facing's kinematics over the hips' chains only and the warped clips sampled at the 30 Hz
frames the tensor keeps (5 rounds): 0.99x (0.98-1.03), 2.16x (2.07-2.16), 1.03x (0.99-1.04);
/ switches off 1.17x, 2.24x, 1.16x (the off build gains the same).  hop+throw's excess is now
almost all its throwBasketball takes' glitch repair (0.21 s of 0.47: ten clips, 6-61 ms each,
HDM_tr_throwBasketball_014 61 ms; no single hot spot, 162 kinematics passes 0.06 s).

Usage::

    python benchmarks/tensor.py [--repeats 60] [--threads N]
    python benchmarks/tensor.py --build [--repeats 7] [--data DIR] [--peer COMMIT]
"""

from __future__ import annotations

import argparse
import importlib.util
import io
import os
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
#: The commit before issue 21's first (39fd801, smooth warping): the build the issue's 20 % is about.
BEFORE_ISSUE_21 = "11c5df7"
BUILD_MODELS = (("grabHighR", "depositFloorR"), ("hopBothLegs1hops", "throwBasketball"),
                ("hopBothLegs1hops", "jogLeftCircle4StepsRstart"))
BUILD_TAKES = 3
BUILD_TARGET = 1.2
#: The stages of a build that ``--build`` times apart (the rest: reading the grid, filtering, root
#: normalisation, resampling to 30 Hz, stacking, the model's other work).
STAGES = ("glitch repair", "warping", "signs and twists", "imputation", "decomposition")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=None, help="rounds (default 60; 7 with --build)")
    parser.add_argument("--threads", type=int, default=None,
                        help="BLAS threads for every library (default: the libraries' own; 1 with --build)")
    parser.add_argument("--build", action="store_true", help="time building models of real clips (issue 21)")
    parser.add_argument("--data", type=Path, default=REPO_ROOT.parent / "shared" / "mocap")
    parser.add_argument("--peer", default=BEFORE_ISSUE_21, help="commit of the build before issue 21")
    args = parser.parse_args()
    threads = 1 if args.threads is None and args.build else args.threads
    if threads is not None:
        for variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
            os.environ[variable] = str(threads)
    if args.build:
        return build_times(args.data, args.peer, args.repeats or 7)
    args.repeats = args.repeats or 60

    import numpy as np
    sys.path.insert(0, str(REPO_ROOT))
    from motion_tensor import MotionModel, build_tensor, hosvd, synthetic_motions
    from motion_tensor.stopwatch import interleaved_times, median_times, run_times
    from motion_tensor.tensor.decomposition import multi_mode_dot
    try:
        import tensorly
        from tensorly.decomposition import tucker
    except ImportError:
        print("tensorly is missing: pip install -r benchmarks/requirements.txt")
        return 2

    tensor = build_tensor(synthetic_motions(n_actors=4, n_styles=3, n_repetitions=2, n_frames=95),
                          align=None)
    data = tensor.data
    assert data.shape == (95, 119, 4, 3, 2), data.shape
    full_rank = list(data.shape)
    square = np.random.default_rng(0).standard_normal((300, 300))

    def ours():
        hosvd(data)

    def peer():
        tucker(data, rank=full_rank, init="svd", n_iter_max=0)

    def numpy_matmul():
        square @ square

    alone_wall, alone_cpu = run_times(ours, args.repeats)
    _, after_matmul = interleaved_times([numpy_matmul, ours], args.repeats)
    ours_interleaved, peer_interleaved = interleaved_times([ours, peer], args.repeats)
    alone = statistics.median(alone_wall)
    after = statistics.median(after_matmul)
    ours_with_peer = statistics.median(ours_interleaved)
    peer_with_ours = statistics.median(peer_interleaved)

    core, factors = hosvd(data)
    peer_core, peer_factors = tucker(data, rank=full_rank, init="svd", n_iter_max=0)
    ours_error = np.max(np.abs(multi_mode_dot(core, factors) - data))
    peer_error = np.max(np.abs(tensorly.tucker_to_tensor((peer_core, peer_factors)) - data))

    model = MotionModel(tensor).truncate({"frame": 40, "dof": 60})
    cell = {"actor": "A2", "style": "grab", "repetition": 1}
    weights = {"style": {"grab": 0.5, "deposit": 0.5}, "actor": {"A1": 0.3, "A4": 0.7}}
    rec_wall, rec_cpu = median_times(lambda: model.reconstruct(cell), args.repeats * 10)
    syn_wall, syn_cpu = median_times(lambda: model.synthesize(weights), args.repeats * 10)
    full_model = MotionModel(tensor)
    full_rec_wall, full_rec_cpu = median_times(lambda: full_model.reconstruct(cell), args.repeats * 10)
    full_syn_wall, full_syn_cpu = median_times(lambda: full_model.synthesize(weights),
                                                 args.repeats * 10)

    ms = 1e3
    threads = "libraries' default" if args.threads is None else str(args.threads)
    print(f"tensor {data.shape} float64, BLAS threads {threads}, numpy {np.__version__}, "
          f"tensorly {tensorly.__version__}, {args.repeats} repeats")
    print(f"{'kernel':56s} {'wall ms':>9s} {'cpu ms':>9s}")
    rows = [
        ("(a) HOSVD (ours), alone", alone, statistics.median(alone_cpu)),
        ("(b) HOSVD (ours), right after a numpy 300x300 matmul", after, float("nan")),
        ("(c) HOSVD (ours), interleaved with tensorly", ours_with_peer, float("nan")),
        ('(c) tensorly tucker(init="svd", n_iter_max=0), interleaved', peer_with_ours, float("nan")),
        ("reconstruct one motion (ranks frame 40, dof 60)", rec_wall, rec_cpu),
        ("synthesize one motion (ranks frame 40, dof 60)", syn_wall, syn_cpu),
        ("reconstruct one motion (full rank)", full_rec_wall, full_rec_cpu),
        ("synthesize one motion (full rank)", full_syn_wall, full_syn_cpu),
    ]
    for name, wall, cpu in rows:
        print(f"{name:56s} {wall * ms:9.3f} {cpu * ms:9.3f}")
    print(f"max reconstruction error at full rank: ours {ours_error:.1e}, tensorly {peer_error:.1e}")
    checks = [
        (f"(b) after a numpy matmul <= 1.3x alone ({after / alone:.2f}x: {after * ms:.2f} vs "
         f"{alone * ms:.2f} ms)", after <= 1.3 * alone),
        (f"(c) >= 8x faster than tensorly, interleaved ({peer_with_ours / ours_with_peer:.1f}x: "
         f"{ours_with_peer * ms:.2f} vs {peer_with_ours * ms:.2f} ms)", peer_with_ours >= 8 * ours_with_peer),
        (f"(a) HOSVD alone <= 10 ms (median wall {alone * ms:.2f} ms)", alone <= 0.010),
        (f"reconstruct <= 0.5 ms (median wall {full_rec_wall * ms:.3f} ms at full rank)",
         max(rec_wall, full_rec_wall) <= 0.0005),
        (f"synthesize <= 1 ms (median wall {full_syn_wall * ms:.3f} ms at full rank)",
         max(syn_wall, full_syn_wall) <= 0.001),
    ]
    for text, ok in checks:
        print(f"{'PASS' if ok else 'MISS'}  {text}")
    return 0 if all(ok for _, ok in checks) else 1


def _core_at(commit: str, folder: Path):
    """The core package at ``commit``, extracted into ``folder`` and imported as a package of its own
    (the core imports itself only relatively), beside this checkout's ``motion_tensor``."""
    archive = subprocess.run(["git", "-C", str(REPO_ROOT), "archive", "--format=tar", commit, "motion_tensor"],
                             check=True, capture_output=True).stdout
    with tarfile.open(fileobj=io.BytesIO(archive)) as tar:
        tar.extractall(folder)
    name = f"motion_tensor_{commit}"
    package = folder / "motion_tensor"
    spec = importlib.util.spec_from_file_location(name, package / "__init__.py",
                                                  submodule_search_locations=[str(package)])
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def _first_takes(data: Path, styles, takes: int) -> list[Path]:
    """Per style and actor, the first ``takes`` HDM05 clips (fewer where the actor has fewer)."""
    paths = []
    for style in styles:
        by_actor: dict[str, list[Path]] = {}
        for path in sorted((data / "hdm05" / "cut_amc" / style).glob(f"HDM_*_{style}_*.amc")):
            by_actor.setdefault(path.name.split("_")[1], []).append(path)
        paths += [path for actor in sorted(by_actor) for path in by_actor[actor][:takes]]
    return paths


@contextmanager
def _stage_clock(stages: dict[str, float]):
    """Process CPU seconds spent in each of today's build stages, summed into ``stages`` while inside."""
    import motion_tensor.tensor.build as build
    import motion_tensor.tensor.model as model
    import motion_tensor.warping.align as align
    patched = [(build, "repaired_clip", STAGES[0]), (align, "align_motions", STAGES[1]),
               (build, "consistent_quaternions", STAGES[2]), (build, "impute_missing", STAGES[3]),
               (model, "hosvd", STAGES[4])]
    originals = [(module, name, getattr(module, name)) for module, name, _ in patched]

    def timed(function, stage):
        def call(*args, **kwargs):
            start = time.process_time()
            try:
                return function(*args, **kwargs)
            finally:
                stages[stage] = stages.get(stage, 0.0) + time.process_time() - start
        return call
    for (module, name, stage), (_, _, original) in zip(patched, originals):
        setattr(module, name, timed(original, stage))
    try:
        yield
    finally:
        for module, name, original in originals:
            setattr(module, name, original)


def build_times(data: Path, peer_commit: str, repeats: int) -> int:
    """Issue 21's build-time target: see the module docstring."""
    sys.path.insert(0, str(REPO_ROOT))
    import motion_tensor as today
    if not (data / "hdm05" / "cut_amc").is_dir():
        print(f"no HDM05 clips under {data}")
        return 2
    ok = True
    with tempfile.TemporaryDirectory(prefix="motion_tensor_peer_") as folder:
        before = _core_at(peer_commit, Path(folder))
        print(f"build_tensor(fill='impute') + MotionModel, {repeats} rounds, median process CPU s "
              f"(wall s); before 21 = the core at {peer_commit}; / before: median (range) of the rounds' ratios")
        print(f"{'model':44s} {'cells':>5s} {'today':>13s} {'switches off':>13s} {'before 21':>13s} "
              f"{'/ before':>19s} {'/ off':>6s}")
        breakdowns = []
        for styles in BUILD_MODELS:
            paths = _first_takes(data, styles, BUILD_TAKES)
            clips, old_clips = today.load_many(paths), before.load_many(paths)
            builds = {
                "today": lambda: today.MotionModel(today.build_tensor(clips, fill="impute", takes="all")),
                "off": lambda: today.MotionModel(today.build_tensor(clips, fill="impute", takes="all",
                                                                    repair_glitches=False, references="one")),
                "before": lambda: before.MotionModel(before.build_tensor(old_clips, fill="impute")),
            }
            cpu = {name: [] for name in builds}
            wall = {name: [] for name in builds}
            stages = {name: [] for name in ("today", "off")}
            for function in builds.values():   # warm-up: imports, segment maps
                function()
            for _ in range(repeats):
                for name, function in builds.items():
                    spent: dict[str, float] = {}
                    with _stage_clock(spent) if name in stages else _no_clock():
                        start, start_cpu = time.perf_counter(), time.process_time()
                        model = function()
                        cpu[name].append(time.process_time() - start_cpu)
                        wall[name].append(time.perf_counter() - start)
                    if name in stages:
                        stages[name].append(spent)
            median = {name: statistics.median(times) for name, times in cpu.items()}
            median_wall = {name: statistics.median(times) for name, times in wall.items()}
            rounds = [t / b for t, b in zip(cpu["today"], cpu["before"])]
            ratio, ratio_off = median["today"] / median["before"], median["today"] / median["off"]
            ok &= ratio <= BUILD_TARGET
            cells = model.tensor.observed.size
            print(f"{' + '.join(styles):44s} {cells:>5d} "
                  + " ".join(f"{median[n]:6.3f} ({median_wall[n]:4.2f})" for n in builds)
                  + f" {ratio:6.2f}x ({min(rounds):.2f}-{max(rounds):.2f}) {ratio_off:5.2f}x")
            breakdowns.append((styles, {name: (median[name], {stage: statistics.median(s.get(stage, 0.0) for s in spent)
                                                              for stage in STAGES})
                                        for name, spent in stages.items()}))
        print("\nby stage, median process CPU s (warping: features, DTW, time maps, resampling along them)")
        print(f"  {'model':44s} {'build':6s} " + " ".join(f"{stage:>16s}" for stage in STAGES + ("the rest",)))
        for styles, builds_by_stage in breakdowns:
            for name, (total, spent) in builds_by_stage.items():
                print(f"  {' + '.join(styles) if name == 'today' else '':44s} {name:6s} "
                      + " ".join(f"{spent[stage]:16.3f}" for stage in STAGES)
                      + f" {total - sum(spent.values()):16.3f}")
    print(f"{'PASS' if ok else 'MISS'}  build time today <= {BUILD_TARGET}x before issue 21 on every model")
    return 0 if ok else 1


@contextmanager
def _no_clock():
    yield


if __name__ == "__main__":
    sys.exit(main())
