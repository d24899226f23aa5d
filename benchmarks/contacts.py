"""Feet of model outputs before and after ``fix_foot_skate``, by measures of their own; and its speed.

Targets (issue 22 §1), on two shared HDM05 models (grabHighR/depositFloorR and
hopBothLegs1hops/jogLeftCircle4StepsRstart, every actor with 3 takes of both,
``build_tensor(clips, fill='impute')``): every 50/50 actor blend and style blend,
each style alone, the default weights and the truncated reconstructions of every
cell at three truncations, after ``fix_foot_skate(motion)`` with default
arguments, measured by :func:`motion_tensor.quality.motion_quality` (never the
fix's own contacts):

- toe speed near the floor (``toe_speed_low``) at most 1.2x the median of the
  source clips (resampled to 30 Hz, unwarped);
- lowest toe (``min_toe_height``) at least -1 cm;
- knees off their hinge at most 1 deg, knee flexion at least -1 deg, measured
  as ``motion_quality`` measures hinges (its ``hinge_off_axis`` and
  ``min_hinge_flexion`` also cover the elbows, which the fix does not touch and
  the model may bend off their hinge already: the knees' own are printed and
  judged);
- ``p99_pop`` at most 2 deg/frame above the unfixed motion's;
- feet on the floor (:func:`floor_share`, this script's measure): of the frames in which
  the body is not in flight by its own root trajectory (the root falling at more than half
  of g, or standing higher than the captures' roots do with a toe on the floor while its
  lowest toe is more than 6 cm up), the share in which the lowest toe point of either foot is within 2 cm of where toes
  rest (each source clip's own resting height, its 5th percentile; the outputs' the median
  of those, 1-3 cm up: HDM05's toe points stand above the sole) is at least half the source
  clips' median share: an animator sees a body that never touches down however slowly its feet glide,
  and the toe speed near the floor counts nothing of a foot held 3 cm up;
- 64 frames fix in at most 20 ms (median, one BLAS thread).

The hop/jog model is judged before (``references="one"``: the jog's four steps
squeezed onto the hop's 22 frames) and after (the default: hop and jog each on a
reference of their own, 61 frames), its outputs as stored and played at their
blended timing (``timing=True``, Blender's Blend Timing default; reconstructions
at their cell's own timing).  On main at 452eeec + references of their own:
grab/deposit 89 of 104 (one reference either way); hop/jog as stored 27 -> 70 of
82 (blends and styles 13 -> 9 of 14: the fix now pops above +2 deg/frame on five
actor blends; 'one' passed them by lifting gliding feet off the floor), at their
timing 55 -> 53 of 82: every blend and style but actor mm/tr (pop +2.1) passes;
the failures are truncated reconstructions, whose frame ranks 20/12/6 now cut a
61-frame tensor (rank 20 of 22 frames was nearly lossless), most failing toe
speed against the pooled clips' median (0.229 m/s) that the hop's own clips
exceed (median 0.25 m/s).  Since the fix releases a held foot at most 0.2 m/s back towards its
path and low-passes the knees' correction off their contacts: grab/deposit 86 of 104, hop/jog
as stored 29 -> 79, at their timing 56 -> 63 of 82; every blend, style and the default weights
add at most 2 deg/frame of p99 pop (actor mm/tr 8.1 -> 12.2 before, 8.8 now); what fails is
reconstructions (toe speed, some pop) and the jog alone on one reference (toe speed).  Since free
feet are lifted by the speed they have once shifted (also where no foot ever stands), contacts are
held from where the foot settled and the root's shared rise is low-passed: grab/deposit 102 of 104,
hop/jog as stored 75 -> 78, at their timing 80 -> 81 of 82; the blends' mean jerk 67 -> 70 m/s^3
(96 before).  With the feet's vertical shifts low-passed (1/30 s): grab/deposit 102, hop/jog 81
and 81 of 82; what fails is reconstructions' pop (the ankle keeping its world orientation under
a knee that turns faster than before) and one hop reconstruction's toe speed at its timing.  With
contacts of at most 0.1 s held a frame before and after: grab/deposit 102 of 104, hop/jog as stored
74 -> 81 of 82, at their timing 81 -> 82 of 82; what fails is three reconstructions' pop.  Judged
on the floor too, that fix passed grab/deposit 101 of 104, hop/jog as stored 46, at their timing 38,
'one' 9 and 33 of 82: it lifted gliding stance feet clear.  Planting the lower foot where it goes
slower than the body passes over it or dips to its slowest: 100, 63, 60, 41 and 61; what fails is
pop (+2-4 deg/frame on jog reconstructions' knees) and the 6/8 reconstructions' floor.  With the
knee's correction turning it no faster than the motion's own p99 pop where its own motion does not:
103, 65, 64, 42 and 63; what fails is the 6/8 reconstructions' floor (and their hips' pop) and
the jog reconstructions' toe speed on one reference.  With planted feet lifted at most 2 cm whatever
gave their contacts (the cap after the lift's running mean, so stepping feet around a contact
still clear the floor): 103, 71, 72, 42 and 67; what fails is hop reconstructions' floor (0.25-0.32
against 0.33), the 6/8 jog reconstructions' pop on the femur and some toe speed on one reference.  With a foot
braking in the floor standing (a blurred hop's landing) and feet more than 12 cm up turning with
their shanks: 104, 71, 73, 44 and 69; what fails is hop reconstructions' floor, the 6/8 jog
reconstructions' femur pop, and on one reference toe speed (two of those also 1.0-1.4 cm low).
Counting a hop's apex as flight (root above where it stands, toes 6 cm up): 104, 79, 75, 45 and
70; off the floor on the default build: 6/8 dg/jog reconstructions, and 6/8 bk/hop/1 at its timing.
With a held foot giving up the least share of its hold (steps of 0.05) that keeps each hip under
the motion's own p99 pop + 1.5 deg/frame: 104, 48, 81, 72 and 79 (from 104, 48, 80, 71, 75); no
pop failure is left on the default build; off the floor: 6/8 dg/jog/1 as stored, and at its
timing bk/hop/1 and dg/jog/1-2.  Sinking the root there instead (searched the same way) lost 1-5.

Timed in the same run, for scale: forward kinematics of the same motion and
``MotionModel.synthesize``.  Needs the shared clips (``MOTION_TENSOR_DATA``,
default ``../shared/mocap``).

Usage::

    python benchmarks/contacts.py [--repeats 15]
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from scipy.ndimage import gaussian_filter1d  # noqa: E402
from common import data_dir, median_seconds  # noqa: E402  (this checkout's core on the path)

from motion_tensor.__main__ import complete_takes  # noqa: E402
from motion_tensor.formats import load_many  # noqa: E402
from motion_tensor.physics.contacts import fix_foot_skate  # noqa: E402
from motion_tensor.preprocess import resample  # noqa: E402
from motion_tensor.physics.landmarks import find_landmarks  # noqa: E402
from motion_tensor.quality import _flexion_signs, _hinge_axes, _rig, _weights, motion_quality  # noqa: E402
from motion_tensor.tensor import build_tensor  # noqa: E402
from motion_tensor.tensor.model import MotionModel  # noqa: E402
from motion_tensor.tensor.timing import retime  # noqa: E402

TARGET_MS = 20.0
TARGET_RATIO = 1.2
LOWEST_TOE = -0.01      # m
HINGE_OFF = 1.0         # deg
FLEXION = -1.0          # deg
POP_ADDED = 2.0         # deg/frame
FLOOR_BAND = 0.02       # m: a toe this close to the floor (or below) is on it
FREE_FALL = 0.5         # share of g: a root falling faster than this is in flight
FLIGHT_BAND = 3 * FLOOR_BAND  # m: a body raised with its lowest toe this far up is in flight
FLOOR_SHARE = 0.5       # of the source clips' median share
GRAVITY = 9.81
TRUNCATIONS = ((20, 26), (12, 16), (6, 8))
MODELS = {"grab/deposit": ("grabHighR", "depositFloorR"),
          "hop/jog": ("hopBothLegs1hops", "jogLeftCircle4StepsRstart")}
REPETITIONS = 3
#: Per model, the builds judged in one run: before (one reference) and after (the default, which
#: gives hop and jog references of their own and leaves grab/deposit on one), the outputs as stored
#: and played at their blended timing (Blender's Blend Timing default).
RUNS = {"grab/deposit": (("auto", False),),
        "hop/jog": (("one", False), ("auto", False), ("one", True), ("auto", True))}


def model_outputs(model: MotionModel, timing: bool = False) -> list[tuple[str, object]]:
    """The outputs judged; with ``timing`` the syntheses blend the cells' timing (``timing=True``,
    Blender's Blend Timing default) and each reconstruction plays at its cell's own timing."""
    tensor = model.tensor
    styles, actors = tensor.labels["style"], tensor.labels["actor"]
    cases = [("default weights", model.synthesize(timing=timing))]
    cases += [(f"style {a}/{b} 50/50", model.synthesize({"style": {a: 0.5, b: 0.5}}, timing=timing))
              for i, a in enumerate(styles) for b in styles[i + 1:]]
    cases += [(f"style {s}", model.synthesize({"style": {s: 1.0}}, timing=timing)) for s in styles]
    cases += [(f"actor {a}/{b} 50/50", model.synthesize({"actor": {a: 0.5, b: 0.5}}, timing=timing))
              for i, a in enumerate(actors) for b in actors[i + 1:]]
    for frame_rank, dof_rank in TRUNCATIONS:
        truncated = model.truncate({"frame": frame_rank, "dof": dof_rank})
        cases += [(f"rec {frame_rank}/{dof_rank} "
                   + "/".join(str(v) for v in tensor.cell_labels(cell).values()),
                   retime(truncated.reconstruct(cell), tensor.warp_times[(slice(None),) + cell])
                   if timing else truncated.reconstruct(cell)) for cell in tensor.cells()]
    return cases


def knee_hinges(motion) -> tuple[float | None, float | None]:
    """The 1-DOF knees' largest rotation off their hinge and smallest flexion (deg), as
    ``motion_quality`` measures hinges (its fields also cover the elbows, which the fix
    does not touch); None on rigs whose knees are not 1-DOF."""
    skel = motion.skeleton
    axes = _hinge_axes(skel)
    marks = find_landmarks(skel).joints()
    knees = [marks[k] for k in ("left_knee", "right_knee") if marks.get(k) in axes]
    if not knees:
        return None, None
    signs = _flexion_signs(skel, axes)
    off, flexion = [], []
    for joint in knees:
        q = motion.rotations[:, joint]
        along = q[:, 1:] @ axes[joint]
        off.append(np.degrees(2.0 * np.arccos(np.sqrt(np.clip(q[:, 0] ** 2 + along ** 2,
                                                              0.0, 1.0)))).max())
        if joint in signs:
            twist = np.degrees(2.0 * np.arctan2(along, q[:, 0]))
            flexion.append((signs[joint] * ((twist + 180.0) % 360.0 - 180.0)).min())
    return float(max(off)), (float(min(flexion)) if flexion else None)


def lowest_toe(motion) -> np.ndarray | None:
    """``(F,)`` height of the lowest toe point of either foot (the toe points ``motion_quality``
    measures); None on rigs without toes."""
    rig = _rig(motion)
    skel = motion.skeleton
    if not rig.toes:
        return None
    up = "xyz".index(skel.up_axis)
    positions = motion.positions(end_sites=rig.sites)
    return np.min([np.einsum("pk,fkc->pfc", _weights(skel, side, rig.sites), positions)[..., up].min(axis=0)
                   for side in rig.toes], axis=0)


def toe_rest(motion) -> float | None:
    """The height a capture's toes rest at: the 5th percentile of :func:`lowest_toe` (HDM05's
    toe points stand 1-3 cm up where the foot is flat on the floor)."""
    lowest = lowest_toe(motion)
    return None if lowest is None else float(np.percentile(lowest, 5))


def _root_height(motion) -> np.ndarray:
    """``(F,)`` the root's height, low-passed over 1/30 s."""
    up = "xyz".index(motion.skeleton.up_axis)
    return gaussian_filter1d(motion.root_translation[:, up], motion.fps / 30.0, mode="nearest")


def _above_standing(motion, lowest: np.ndarray, rest: float) -> np.ndarray | None:
    """``(F,)`` the root's height above where it stands: its median height over the frames
    whose lowest toe is within :data:`FLIGHT_BAND` of ``rest`` (a hop's flight frames raise
    the median of them all).  None where no frame has its toes that low."""
    height = _root_height(motion)
    down = lowest <= rest + FLIGHT_BAND
    return height - np.median(height[down]) if down.any() else None


def standing_rise(motion, rest: float) -> float | None:
    """How high the root of a capture stands above where it stands (:func:`_above_standing`)
    while a toe is on the floor (within :data:`FLOOR_BAND` of ``rest``): the 95th percentile
    over those frames.  None where no toe touches."""
    lowest = lowest_toe(motion)
    if lowest is None or not np.any(lowest <= rest + FLOOR_BAND):
        return None
    return float(np.percentile(_above_standing(motion, lowest, rest)[lowest <= rest + FLOOR_BAND], 95))


def floor_share(motion, rest: float, rise: float = np.inf) -> float | None:
    """Of the frames in which ``motion`` is not in flight, the share in which the lowest toe
    point of either foot is at most :data:`FLOOR_BAND` above ``rest`` (the height toes rest
    at).  In flight: the root's vertical acceleration (low-passed over 1/30 s) below
    -:data:`FREE_FALL` g, nothing holding the body up; or the root more than ``rise`` above
    where it stands (:func:`_above_standing`; ``rise`` the most the captures' roots stand
    above that with a toe on the floor, :func:`standing_rise`) with the lowest toe more than
    :data:`FLIGHT_BAND` above ``rest``: near a hop's apex the root decelerates at only 0.2-0.5
    g.  A body whose feet hover through its whole motion has no frame to stand at and stays
    off the floor, however high its root.  None on rigs without toes."""
    lowest = lowest_toe(motion)
    if lowest is None:
        return None
    height = _root_height(motion)
    acceleration = np.gradient(np.gradient(height)) * motion.fps ** 2
    supported = acceleration >= -FREE_FALL * GRAVITY
    above = _above_standing(motion, lowest, rest)
    if above is not None:
        supported &= ~((above > rise) & (lowest > rest + FLIGHT_BAND))
    return float(np.mean(lowest[supported] <= rest + FLOOR_BAND)) if supported.any() else None


def floor_reference(sources) -> tuple[float, float, float]:
    """What the source clips (30 Hz) give :func:`floor_share`: the height toes rest at (the
    median of the clips' :func:`toe_rest`), how high a root stands above where it stands with
    a toe on the floor (the median of the clips' :func:`standing_rise`), and the median of the
    clips' shares, each clip against its own resting height."""
    rests = [toe_rest(c) for c in sources]
    rise = float(np.median([r for r in (standing_rise(c, rest) for c, rest in zip(sources, rests))
                            if r is not None]))
    share = float(np.median([floor_share(c, rest, rise) for c, rest in zip(sources, rests)]))
    return float(np.median(rests)), rise, share


def failures(before, after, limit: float, knee, floor=(None, None)) -> list[str]:
    """What fails after the fix; ``knee`` is :func:`knee_hinges` of the fixed motion, ``floor``
    the fixed motion's :func:`floor_share` and the least the target allows."""
    found = []
    if floor[0] is not None and floor[0] < floor[1]:
        found.append("off floor")
    off_hinge, flexion = knee
    if after.toe_speed_low is not None and after.toe_speed_low > limit:
        found.append("toe speed")
    if after.min_toe_height is not None and after.min_toe_height < LOWEST_TOE:
        found.append("lowest toe")
    if off_hinge is not None and off_hinge > HINGE_OFF:
        found.append("knee hinge")
    if flexion is not None and flexion < FLEXION:
        found.append("knee flexion")
    if after.p99_pop is not None and after.p99_pop > before.p99_pop + POP_ADDED:
        found.append("pop")
    return found


def _value(value, scale=1.0, digits=2) -> str:
    return "n/a" if value is None else f"{scale * value:.{digits}f}"


def report_model(name: str, styles, data: Path, references: str = "auto",
                 timing: bool = False) -> tuple[int, int, object]:
    clips = load_many(complete_takes(data, styles, REPETITIONS))
    model = MotionModel(build_tensor(clips, fill="impute", references=references))
    name = f"{name}, references={references!r}" + (", timing=True" if timing else "")
    speeds = [q.toe_speed_low for q in (motion_quality(resample(c, fps=30.0)) for c in clips)
              if q.toe_speed_low is not None]
    limit = TARGET_RATIO * float(np.median(speeds))
    rest, rise, source_floor = floor_reference([resample(c, fps=30.0) for c in clips])
    least_floor = FLOOR_SHARE * source_floor
    print(f"## {name}: {len(clips)} clips, {model.tensor.n_frames} frames; source clips (30 Hz) "
          f"toe speed near the floor median {np.median(speeds):.3f} m/s, limit {limit:.3f} m/s; "
          f"feet on the floor median {source_floor:.2f} of their frames, least {least_floor:.2f} "
          f"(toes within {100 * FLOOR_BAND:.0f} cm of where they rest, median {100 * rest:.1f} cm up; "
          f"in flight also where the root is {100 * rise:.1f} cm above where it stands and the toes "
          f"{100 * FLIGHT_BAND:.0f} cm up)\n")
    print(f"{'model output':<44} {'toe m/s':>13} {'lowest toe cm':>15} {'knee off':>11} "
          f"{'knee flex':>13} {'p99 pop':>13} {'on floor':>12}  failing")
    rows, failed = [], 0
    for label, motion in model_outputs(model, timing):
        fixed = fix_foot_skate(motion)
        before, after = motion_quality(motion), motion_quality(fixed)
        knees = knee_hinges(motion), knee_hinges(fixed)
        floors = floor_share(motion, rest, rise), floor_share(fixed, rest, rise)
        wrong = failures(before, after, limit, knees[1], (floors[1], least_floor))
        failed += bool(wrong)
        rows.append((label, before, after, wrong, knees, floors))
    for label, before, after, wrong, (knee_before, knee_after), floors in rows:
        if label.startswith("rec") and not wrong:
            continue
        print(f"{label:<44} {_value(before.toe_speed_low):>5} -> {_value(after.toe_speed_low):<5} "
              f"{_value(before.min_toe_height, 100, 1):>6} -> {_value(after.min_toe_height, 100, 1):<5} "
              f"{_value(knee_before[0], 1, 1):>4} -> {_value(knee_after[0], 1, 1):<4} "
              f"{_value(knee_before[1], 1, 1):>5} -> {_value(knee_after[1], 1, 1):<5} "
              f"{_value(before.p99_pop, 1, 1):>5} -> {_value(after.p99_pop, 1, 1):<5} "
              f"{_value(floors[0]):>4} -> {_value(floors[1]):<4}  {', '.join(wrong)}")
    for frame_rank, dof_rank in TRUNCATIONS:
        group = [r for r in rows if r[0].startswith(f"rec {frame_rank}/{dof_rank} ")]
        worst = lambda k, f=max: f((getattr(r[2], k) for r in group  # noqa: E731
                                    if getattr(r[2], k) is not None), default=None)
        off = max((r[4][1][0] for r in group if r[4][1][0] is not None), default=None)
        flexion = min((r[4][1][1] for r in group if r[4][1][1] is not None), default=None)
        on_floor = min((r[5][1] for r in group if r[5][1] is not None), default=None)
        print(f"{f'{len(group)} reconstructions {frame_rank}/{dof_rank}, worst after':<44} "
              f"{'':>5}    {_value(worst('toe_speed_low')):<5} {'':>6}    "
              f"{_value(worst('min_toe_height', min), 100, 1):<5} {'':>4}    "
              f"{_value(off, 1, 1):<4} {'':>5}    "
              f"{_value(flexion, 1, 1):<5} {'':>13} {'':>4}    {_value(on_floor):<4}  "
              f"{sum(bool(r[3]) for r in group)} failing")
    print(f"\n{name}: {len(rows) - failed} of {len(rows)} outputs meet every target\n")
    return failed, len(rows), model


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=15)
    args = parser.parse_args(argv)
    data = data_dir()
    if not complete_takes(data, MODELS["grab/deposit"], REPETITIONS):
        print(f"no HDM05 clips under {data}: nothing to measure")
        return 1
    model = None
    summary = []
    for name, styles in MODELS.items():
        for references, timing in RUNS[name]:
            failed, total, built = report_model(name, styles, data, references, timing)
            summary.append(f"{name}, references={references!r}{', timing=True' if timing else ''}: "
                           f"{total - failed} of {total} outputs meet every target")
            model = model or built
    print("\n".join(summary) + "\n")
    tensor = model.tensor
    blend = model.synthesize({"style": dict.fromkeys(tensor.labels["style"], 0.5)})
    timed = {
        f"fix_foot_skate, {blend.n_frames} frames": lambda: fix_foot_skate(blend),
        "peer: forward kinematics (positions + world rotations)":
            lambda: (blend.positions(), blend.world_rotations()),
        "peer: MotionModel.synthesize": lambda: model.synthesize(
            {"style": dict.fromkeys(tensor.labels["style"], 0.5)}),
    }
    results = {name: median_seconds(function, args.repeats) for name, function in timed.items()}
    fix_ms = 1e3 * results[next(iter(timed))][0]
    print(f"{'timed (median of ' + str(args.repeats) + ')':<60} {'wall ms':>8} {'cpu ms':>8} "
          f"{'best ms':>8} {'x fix':>6}")
    for name, (wall, cpu, best) in results.items():
        print(f"{name:<60} {1e3 * wall:8.2f} {1e3 * cpu:8.2f} {1e3 * best:8.2f} "
              f"{1e3 * wall / fix_ms:6.2f}")
    print(f"\nfix_foot_skate: {fix_ms:.2f} ms for {blend.n_frames} frames "
          f"(target <= {TARGET_MS} ms): {'met' if fix_ms <= TARGET_MS else 'NOT met'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
