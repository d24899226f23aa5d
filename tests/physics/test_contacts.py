"""Foot contacts, foot skate and the two-bone-IK fix, on procedural and real motions."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from rigs import humanoid
from tolerances import EPS

from motion_tensor.errors import MotionTensorError
from motion_tensor.physics.contacts import (
    CONTACT_HEIGHT, RELEASE_HEIGHT, blended_contacts, fix_foot_skate, foot_contacts,
    foot_skate,
)
from motion_tensor.physics.contacts.detect import _foot_rig
from motion_tensor.physics.landmarks import find_landmarks
from motion_tensor.quality import motion_quality
from motion_tensor.rotations import euler_to_quat, quat_angle
from motion_tensor.skeleton import Motion

FPS = 60.0


def standing(n_frames: int, drift: float = 0.0, heights=None, seed: int = 0) -> Motion:
    """A figure standing with slightly bent knees and swaying upper body, its pelvis drifting
    forward at ``drift`` m/s (so planted feet skate) and lifted by ``heights`` (m, per frame)."""
    skel = humanoid("mixamo")
    rng = np.random.default_rng(seed)
    angles = np.zeros((n_frames, skel.n_joints, 3))
    joints = find_landmarks(skel).joints()
    t = np.arange(n_frames) / FPS
    for side in ("left", "right"):
        angles[:, joints[f"{side}_hip"], 0] = -10.0
        angles[:, joints[f"{side}_knee"], 0] = 20.0
        angles[:, joints[f"{side}_ankle"], 0] = -10.0
    for name in ("mixamorig:Spine", "mixamorig:Spine2", "mixamorig:LeftArm", "mixamorig:Neck"):
        angles[:, skel.index(name)] = 15.0 * np.sin(2 * np.pi * 0.7 * t[:, None]
                                                    + rng.uniform(0, 6, 3))
    rotations = euler_to_quat(angles, "xyz", degrees=True)
    lift = np.zeros(n_frames) if heights is None else np.asarray(heights, dtype=float)
    root = np.column_stack([np.zeros(n_frames), 0.95 + lift, drift * t])
    motion = Motion(skel, FPS, root, rotations, name="standing")
    # Put the soles on the floor: the feet's lowest point at height 0 when not lifted.
    soles = motion.positions()[:, [joints["left_ankle"], joints["right_ankle"],
                                   joints["left_toe"], joints["right_toe"]], 1].min(axis=1)
    root[:, 1] -= soles - lift
    return motion.copy(root_translation=root)


def test_planted_feet_are_in_contact_and_skate_at_the_drift_speed():
    motion = standing(90, drift=0.1)
    contacts = foot_contacts(motion)
    assert contacts.shape == (90, 2) and contacts.all()
    assert foot_skate(motion) == pytest.approx(0.1, rel=1e-6)
    assert foot_skate(standing(90)) == pytest.approx(0.0, abs=1e-12)


def test_contacts_have_hysteresis():
    # Feet on the floor, lifted to between the two thresholds (contact kept), above the
    # release height (contact ends), back between the thresholds (no new contact), down.
    between = 0.5 * (CONTACT_HEIGHT + RELEASE_HEIGHT)
    profile = np.concatenate([np.zeros(30), np.full(30, between), np.full(30, 0.2),
                              np.full(30, between), np.zeros(30)])
    contacts = foot_contacts(standing(len(profile), heights=profile))
    expected = np.concatenate([np.ones(60), np.zeros(60), np.ones(30)]).astype(bool)
    assert np.array_equal(contacts[:, 0], expected) and np.array_equal(contacts[:, 1], expected)


def _leg_joints(motion: Motion) -> list[int]:
    joints = find_landmarks(motion.skeleton).joints()
    return [joints[f"{s}_{l}"] for s in ("left", "right") for l in ("hip", "knee", "ankle")]


def test_feet_held_against_a_drifting_body_stay_planted_and_the_body_keeps_its_path():
    motion = standing(120, drift=0.15)
    fixed = fix_foot_skate(motion)
    before, after = motion_quality(motion), motion_quality(fixed)
    assert before.toe_speed_low == pytest.approx(0.15, rel=1e-3)
    assert after.toe_speed_low < 0.01 * before.toe_speed_low  # measured without contacts
    # The legs do the work: the root keeps its path across the floor (it was pulled back
    # before), sinking at most a little where the legs straighten.
    assert np.allclose(fixed.root_translation[:, [0, 2]], motion.root_translation[:, [0, 2]],
                       atol=1e-9)
    assert np.abs(fixed.root_translation[:, 1] - motion.root_translation[:, 1]).max() < 0.01
    legs = _leg_joints(motion)
    others = np.setdiff1d(np.arange(motion.skeleton.n_joints), legs)
    assert np.allclose(quat_angle(fixed.rotations[:, others], motion.rotations[:, others]), 0.0,
                       atol=1e-7)


def test_sunk_feet_are_lifted_onto_the_floor_smoothly():
    # The figure sinks 6 cm into the floor for a second, its feet planted.
    t = np.arange(150) / FPS
    sink = -0.06 * np.clip(np.minimum(t - 0.5, 2.0 - t) / 0.25, 0.0, 1.0)
    motion = standing(150, heights=sink)
    assert motion_quality(motion).min_toe_height == pytest.approx(-0.06, abs=1e-3)
    fixed = fix_foot_skate(motion)
    quality = motion_quality(fixed)
    assert quality.min_toe_height > -1e-6       # no toe below the floor (it stayed there before)
    assert quality.toe_speed_low < 1e-3
    assert quality.p99_pop <= motion_quality(motion).p99_pop + 0.5


def with_left_hip(motion: Motion, forwards, sideways) -> Motion:
    """``motion`` with its left hip turned ``forwards`` about x and ``sideways`` about z
    (degrees, functions of the time in seconds), the leg's foot swinging near the floor."""
    t = np.arange(motion.n_frames) / FPS
    rotations = motion.rotations.copy()
    rotations[:, find_landmarks(motion.skeleton).joints()["left_hip"]] = euler_to_quat(
        np.column_stack(np.broadcast_arrays(forwards(t), 0.0, sideways(t))), "xyz", degrees=True)
    return motion.copy(rotations=rotations)


def test_a_foot_that_travels_is_not_held_whatever_the_given_contacts_say():
    # The left leg swings forwards and back near the floor: 0.4 m of travel each way.
    swinging = with_left_hip(standing(120), lambda t: -10.0 - 25.0 * np.sin(np.pi * t), lambda t: 0.0)
    held = fix_foot_skate(swinging, np.ones((120, 2), dtype=bool))
    left_ankle = find_landmarks(swinging.skeleton).joints()["left_ankle"]
    travel = np.ptp(swinging.positions()[:, left_ankle, 2])
    assert np.ptp(held.positions()[:, left_ankle, 2]) > 0.5 * travel


def test_feet_sliding_apart_are_held_by_ik_on_the_legs_only():
    # The left leg swings sideways: its foot slides in an arc while the right one stands.
    motion = with_left_hip(standing(120), lambda t: -10.0, lambda t: 5.0 * np.sin(np.pi * t))
    contacts = foot_contacts(motion)
    assert contacts.all()
    fixed = fix_foot_skate(motion)
    assert foot_skate(motion, contacts) > 0.02 and foot_skate(fixed, contacts) < 1e-6
    legs = _leg_joints(motion)
    others = np.setdiff1d(np.arange(motion.skeleton.n_joints), legs)
    assert np.allclose(quat_angle(fixed.rotations[:, others], motion.rotations[:, others]), 0.0,
                       atol=1e-7)
    assert quat_angle(fixed.rotations[:, legs], motion.rotations[:, legs], degrees=True).max() > 1.0
    # The feet keep their world orientation: the toes stay in line with the held ankle.
    for ankle in legs[2::3]:
        before, after = motion.world_rotations()[:, ankle], fixed.world_rotations()[:, ankle]
        assert np.allclose(quat_angle(before, after), 0.0, atol=1e-7)


def test_feet_gliding_over_the_floor_where_no_foot_ever_stands_are_lifted_clear_smoothly():
    # The pelvis drifts at 0.45 m/s: both feet glide along the floor, too fast for a contact
    # to start (a truncated reconstruction's feet do this), and were left gliding.
    motion = standing(120, drift=0.45)
    assert not foot_contacts(motion).any()
    before = motion_quality(motion)
    assert before.toe_speed_low == pytest.approx(0.45, rel=1e-3)
    fixed = fix_foot_skate(motion)
    after = motion_quality(fixed)
    # By the measure without contacts: no toe travels near the floor any more ...
    assert after.toe_speed_low is None or after.toe_speed_low < 0.1 * before.toe_speed_low
    assert after.min_toe_height > 0.0
    # ... lifted smoothly, the body keeping its path across the floor.
    assert after.p99_pop <= before.p99_pop + 0.5
    assert np.allclose(fixed.root_translation[:, [0, 2]], motion.root_translation[:, [0, 2]],
                       atol=1e-9)


def test_fix_of_feet_standing_still_on_the_floor_changes_nothing():
    motion = standing(60)
    fixed = fix_foot_skate(motion, np.zeros((60, 2), dtype=bool))
    assert np.allclose(quat_angle(fixed.rotations, motion.rotations), 0.0, atol=1e-6)
    assert np.allclose(fixed.root_translation, motion.root_translation, atol=1e-9)


def test_a_skeleton_built_anew_with_the_same_contents_finds_the_feet_found_before():
    # The live path fixes a copy of the rig scaled to the source's size, built anew on every
    # slider change: its feet are found once, and a skeleton that differs is not taken for it.
    motion = standing(30, drift=0.1)
    skel = motion.skeleton
    rebuilt = motion.copy(skeleton=replace(skel))
    smaller = motion.copy(skeleton=replace(skel, offsets=0.5 * skel.offsets))
    assert _foot_rig(rebuilt) is _foot_rig(motion)
    assert _foot_rig(smaller) is not _foot_rig(motion)
    assert np.array_equal(_foot_rig(smaller).lower_body.offsets, 0.5 * _foot_rig(motion).lower_body.offsets)
    assert np.array_equal(fix_foot_skate(rebuilt).rotations, fix_foot_skate(motion).rotations)


def test_contacts_of_the_wrong_shape_are_refused():
    motion = standing(10)
    with pytest.raises(MotionTensorError, match=r"contacts must have shape \(10, 2\)"):
        fix_foot_skate(motion, np.ones((9, 2), dtype=bool))


def test_blended_contacts_weigh_the_cells():
    grid = np.zeros((3, 1, 4, 2), dtype=bool)  # 3 actors x 1 style, 4 frames
    grid[0, 0, :2] = True
    grid[1, 0, 1:3] = True
    grid[2, 0, 1] = True
    one_hot = blended_contacts(grid, [[0.0, 1.0, 0.0], [1.0]])
    assert np.array_equal(one_hot, grid[1, 0])
    majority = blended_contacts(grid, {"actor": [1.0, 1.0, 1.0], "style": [2.0]})
    assert np.array_equal(majority[:, 0], [False, True, False, False])
    with pytest.raises(MotionTensorError, match="do not fit the tensor grid"):
        blended_contacts(grid, [[1.0, 0.0], [1.0]])


# --------------------------------------------------------------- the demo model (real data)

def _shared_model(mocap_dir, styles, references="auto"):
    """Clips and model of issue 22's shared models: every actor with 3 takes of both styles."""
    from motion_tensor.__main__ import complete_takes
    from motion_tensor.formats import load_many
    from motion_tensor.tensor import build_tensor
    from motion_tensor.tensor.model import MotionModel
    clips = load_many(complete_takes(mocap_dir, styles, 3))
    return clips, MotionModel(build_tensor(clips, fill="impute", references=references))


@pytest.fixture(scope="module")
def grab_model(mocap_dir):
    return _shared_model(mocap_dir, ("grabHighR", "depositFloorR"))


@pytest.fixture(scope="module")
def hop_model(mocap_dir):
    return _shared_model(mocap_dir, ("hopBothLegs1hops", "jogLeftCircle4StepsRstart"))


def test_model_blends_stand_by_independent_measures_after_the_fix(grab_model):
    from motion_tensor.preprocess import resample
    clips, model = grab_model
    source = np.median([q.toe_speed_low for q in (motion_quality(resample(c, fps=30.0))
                                                  for c in clips) if q.toe_speed_low is not None])
    actors, styles = model.tensor.labels["actor"], model.tensor.labels["style"]
    blends = [model.synthesize(), model.synthesize({"style": dict.fromkeys(styles, 0.5)})]
    blends += [model.synthesize({"actor": {a: 0.5, b: 0.5}})
               for i, a in enumerate(actors) for b in actors[i + 1:]]
    before = [motion_quality(m) for m in blends]
    after = [motion_quality(fix_foot_skate(m)) for m in blends]
    # The blends skate and sink their toes before (up to 18 cm with per-frame signs, 10 cm since) ...
    assert max(q.toe_speed_low for q in before) > 2.0 * source
    assert min(q.min_toe_height for q in before) < -0.05
    # ... and stand after, by measures that know nothing of the fix's contacts: toe speed near
    # the floor within 1.2x the captures', no toe below the floor by more than 1 cm, knees on
    # their hinges (HDM05 knees have one rotation channel; hinge_off_axis also covers the
    # elbows, which the fix leaves as the model made them).
    assert max(q.toe_speed_low for q in after) <= 1.2 * source
    assert min(q.min_toe_height for q in after) >= -0.01
    assert max(_knees_off_hinge(fix_foot_skate(m)) for m in blends) <= 1.0
    # The root rising and sinking with both feet moves every joint: unsmoothed it raised the
    # blends' mean jerk 67 -> 96 m/s^3.
    assert (np.mean([q.mean_jerk for q in after])
            <= 1.1 * np.mean([q.mean_jerk for q in before]))


def test_truncated_reconstructions_stand_after_the_fix(grab_model):
    # Truncated, a cell's feet glide along the floor at 0.3-0.8 m/s between its contacts
    # (too fast for a contact to start) and its released feet catch up with their path
    # faster than they went: toe speed near the floor stayed 0.29 m/s at ranks 12/16
    # (limit 0.14).  Measured without the fix's contacts.
    from motion_tensor.preprocess import resample
    clips, model = grab_model
    source = np.median([q.toe_speed_low for q in (motion_quality(resample(c, fps=30.0))
                                                  for c in clips) if q.toe_speed_low is not None])
    truncated = model.truncate({"frame": 12, "dof": 16})
    cells = list(model.tensor.cells())
    motions = [truncated.reconstruct(cell) for cell in cells]
    after = [motion_quality(fix_foot_skate(m)) for m in motions]
    assert max(q.toe_speed_low for q in after if q.toe_speed_low is not None) <= 1.2 * source
    assert min(q.min_toe_height for q in after) >= -0.01
    # A standing motion keeps standing: its feet are held on the floor, not lifted off it.
    assert all(q.toe_speed_low is not None for q in after)


def test_short_touches_of_hop_reconstructions_stand_still(hop_model):
    # Played at its cell's timing, a 6/8 reconstruction of a hop touches down for two
    # frames; the foot slid from them at once (0.5 m/s by the measure's central differences
    # on the frame it left): toe speed near the floor 0.25 m/s against a limit of 0.23.
    from motion_tensor.preprocess import resample
    from motion_tensor.tensor.timing import retime
    clips, model = hop_model
    source = np.median([q.toe_speed_low for q in (motion_quality(resample(c, fps=30.0))
                                                  for c in clips) if q.toe_speed_low is not None])
    tensor = model.tensor
    truncated = model.truncate({"frame": 6, "dof": 8})
    motions = [retime(truncated.reconstruct(cell), tensor.warp_times[(slice(None),) + cell])
               for cell in tensor.cells()]
    after = [motion_quality(fix_foot_skate(m)) for m in motions]
    assert max(q.toe_speed_low for q in after if q.toe_speed_low is not None) <= 1.2 * source
    assert min(q.min_toe_height for q in after) >= -0.01


def _knees_off_hinge(motion: Motion) -> float:
    """The 1-DOF knees' largest rotation off their hinge axis (deg), as motion_quality
    measures hinges."""
    from motion_tensor.quality import _hinge_axes
    axes = _hinge_axes(motion.skeleton)
    joints = find_landmarks(motion.skeleton).joints()
    knees = [joints[f"{side}_knee"] for side in ("left", "right")]
    assert all(knee in axes for knee in knees)
    q = motion.rotations[:, knees]
    along = np.einsum("fkc,kc->fk", q[..., 1:], np.stack([axes[k] for k in knees]))
    return float(np.degrees(2.0 * np.arccos(np.sqrt(np.clip(q[..., 0] ** 2 + along ** 2,
                                                              0.0, 1.0)))).max())


@pytest.mark.parametrize("timing", [False, True], ids=["as stored", "blended timing"])
def test_fix_adds_no_pop_to_hop_jog_actor_blends(hop_model, timing):
    # A blend's foot hovering through its contact is pulled down to the floor; released, it
    # went back to its own path within 5 frames and its knee unwound 13 deg of correction
    # with it: +4.1 deg/frame of p99 pop on actor mm/tr, over +2 on five of ten blends.
    _, model = hop_model
    actors = model.tensor.labels["actor"]
    blends = [model.synthesize({"actor": {a: 0.5, b: 0.5}}, timing=timing)
              for i, a in enumerate(actors) for b in actors[i + 1:]]
    fixed = [fix_foot_skate(m) for m in blends]
    added = [motion_quality(f).p99_pop - motion_quality(m).p99_pop for m, f in zip(blends, fixed)]
    assert max(added) <= 2.0
    # ... with the floor kept.
    assert min(motion_quality(f).min_toe_height for f in fixed) >= -0.01



def _contacts_benchmark():
    """benchmarks/contacts.py, whose feet-on-the-floor measure (``floor_share``) the tests judge by."""
    import importlib.util
    import sys
    from conftest import REPO_ROOT
    sys.path.insert(0, str(REPO_ROOT / "benchmarks"))   # its ``common``
    spec = importlib.util.spec_from_file_location("motion_tensor_contacts_benchmark",
                                                  REPO_ROOT / "benchmarks" / "contacts.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def floor_measure():
    return _contacts_benchmark()


def _hop_reconstruction(hop_model, floor_measure, labels: tuple, ranks: dict):
    """The captures at 30 Hz, the floor reference the benchmark measures them by (toes' rest
    height, the root's rise, the least share on the floor) and the hop/jog model's ``labels`` cell
    reconstructed at ``ranks``, played at its cell's timing."""
    from motion_tensor.preprocess import resample
    from motion_tensor.tensor.timing import retime
    clips, model = hop_model
    sources = [resample(c, fps=30.0) for c in clips]
    tensor = model.tensor
    cell = next(cell for cell in tensor.cells() if tuple(tensor.cell_labels(cell).values()) == labels)
    motion = retime(model.truncate(ranks).reconstruct(cell), tensor.warp_times[(slice(None),) + cell])
    return sources, floor_measure.floor_reference(sources), motion


def test_feet_on_the_floor_counts_a_hops_apex_as_flight_but_no_hovering_gait(hop_model, floor_measure):
    # Near a hop's apex the root decelerates at only 0.2-0.5 g: a blurred hop reconstruction
    # played at its cell's timing, its root 10-13 cm above where it stands and both feet 8-10
    # cm up, counted as supported and off the floor there (0.30 < 0.33) ...
    sources, (rest, rise, source), motion = _hop_reconstruction(
        hop_model, floor_measure, ("dg", "hopBothLegs1hops", 3), {"frame": 12, "dof": 16})
    hop = fix_foot_skate(motion)
    assert floor_measure.floor_share(hop, rest) < 0.5 * source
    assert floor_measure.floor_share(hop, rest, rise) >= 0.5 * source
    # ... while a jog whose feet hover 3-4 cm, or whose feet and root are both lifted 8 cm,
    # through the whole gait is still off the floor.
    jogs = [c for c in sources if "jogLeftCircle4StepsRstart" in c.name]
    for lift in (0.035, 0.08):
        for jog in jogs:
            root = jog.root_translation.copy()
            root[:, "xyz".index(jog.skeleton.up_axis)] += lift
            lifted = jog.copy(root_translation=root)
            assert floor_measure.floor_share(lifted, rest, rise) < 0.5 * source, (jog.name, lift)


def test_jog_reconstructions_stand_on_the_floor_instead_of_hovering(hop_model, floor_measure):
    # Truncated, a jog's stance foot glides at 0.3-0.9 m/s (the body passing over it at 1.3-2
    # m/s): too fast for a contact, it was lifted clear with the swinging one, and 20/26 and
    # 12/16 reconstructions of the jog spent as little as 0-27% of their supported frames with
    # a toe on the floor against a median of 66% for the captures (each against the height its
    # toes rest at): bodies that never touch down, which the toe speed near the floor counts as
    # no skate (a foot held 3 cm up is never near the floor).
    from motion_tensor.preprocess import resample
    clips, model = hop_model
    sources = [resample(c, fps=30.0) for c in clips]
    rest, rise, source = floor_measure.floor_reference(sources)
    tensor = model.tensor
    jog = [cell for cell in tensor.cells()
           if "jogLeftCircle4StepsRstart" in tensor.cell_labels(cell).values()]
    motions = [model.truncate({"frame": f, "dof": d}).reconstruct(cell)
               for f, d in ((20, 26), (12, 16)) for cell in jog]
    fixed = [fix_foot_skate(m) for m in motions]
    assert min(floor_measure.floor_share(f, rest, rise) for f in fixed) >= 0.5 * source
    # ... and stand still there, by the measure that knows nothing of the fix's contacts.
    speeds = [q.toe_speed_low for q in (motion_quality(c) for c in sources) if q.toe_speed_low is not None]
    assert max(motion_quality(f).toe_speed_low for f in fixed) <= 1.2 * np.median(speeds)
    assert min(motion_quality(f).min_toe_height for f in fixed) >= -0.01


def _jog_reconstructions_fixed(hop_model, ranks: dict, timing: bool) -> tuple[list, list]:
    """The hop/jog model's jog cells reconstructed at ``ranks`` (played at their cells' timing with
    ``timing``), unfixed and after ``fix_foot_skate``."""
    from motion_tensor.tensor.timing import retime
    _, model = hop_model
    tensor = model.tensor
    truncated = model.truncate(ranks)
    jog = [cell for cell in tensor.cells()
           if "jogLeftCircle4StepsRstart" in tensor.cell_labels(cell).values()]
    motions = [retime(truncated.reconstruct(cell), tensor.warp_times[(slice(None),) + cell])
               if timing else truncated.reconstruct(cell) for cell in jog]
    return motions, [fix_foot_skate(m) for m in motions]


@pytest.mark.parametrize("timing", [False, True], ids=["as stored", "own timing"])
def test_fix_adds_no_pop_to_jog_reconstructions(hop_model, timing):
    # A 20/26 jog reconstruction's landing foot is held while it still travels, and the swing
    # between two holds carries a world shift that the folding leg turns into a knee correction
    # going from +17 to -9 deg: the knee popped 2-2.6 deg/frame above the unfixed motion's.
    motions, fixed = _jog_reconstructions_fixed(hop_model, {"frame": 20, "dof": 26}, timing)
    added = [motion_quality(f).p99_pop - motion_quality(m).p99_pop for m, f in zip(motions, fixed)]
    assert max(added) <= 2.0
    assert min(motion_quality(f).min_toe_height for f in fixed) >= -0.01


@pytest.mark.parametrize("timing", [False, True], ids=["as stored", "own timing"])
def test_a_held_foot_the_body_passes_fast_slides_rather_than_popping_the_hip(hop_model, timing):
    # 6/8 jog reconstructions' stance feet glide at 1.2-1.5 m/s under a body at about 1.8 m/s:
    # held for 3-5 frames, the femur turned 6-8 deg/frame against its own 3-5 (p99 pop +2.0 to
    # +3.1 deg/frame on dg/2 and mm/2 as stored, dg/3, mm/2 and tr/1-3 at their timing).
    motions, fixed = _jog_reconstructions_fixed(hop_model, {"frame": 6, "dof": 8}, timing)
    added = [motion_quality(f).p99_pop - motion_quality(m).p99_pop for m, f in zip(motions, fixed)]
    assert max(added) <= 2.0
    assert max(motion_quality(f).toe_speed_low for f in fixed) <= 0.229


def test_a_hop_reconstruction_stands_on_its_landing_instead_of_hovering(hop_model, floor_measure):
    # Played at its cell's timing, a 20/26 reconstruction of tr's second hop slides its feet
    # into the landing at 0.7-1 m/s below the floor: too fast for a contact, they were lifted
    # clear and the root with them, a toe on the floor on 0.29 of its supported frames against
    # 0.33 (half the captures' median).  Braking in the floor, they stand.
    sources, (rest, rise, source), motion = _hop_reconstruction(
        hop_model, floor_measure, ("tr", "hopBothLegs1hops", 2), {"frame": 20, "dof": 26})
    fixed = fix_foot_skate(motion)
    assert floor_measure.floor_share(fixed, rest, rise) >= 0.5 * source
    speeds = [q.toe_speed_low for q in (motion_quality(c) for c in sources) if q.toe_speed_low is not None]
    assert motion_quality(fixed).toe_speed_low <= 1.2 * np.median(speeds)
    assert motion_quality(fixed).min_toe_height >= -0.01


def _reconstruction(shared_model, labels: tuple, ranks: dict):
    """A shared model's ``labels`` cell reconstructed at ``ranks``, as stored."""
    _, model = shared_model
    tensor = model.tensor
    cell = next(cell for cell in tensor.cells() if tuple(tensor.cell_labels(cell).values()) == labels)
    return model.truncate(ranks).reconstruct(cell)


def _fixed_adds_no_pop_nor_sinks(motion) -> None:
    fixed = fix_foot_skate(motion)
    assert motion_quality(fixed).p99_pop <= motion_quality(motion).p99_pop + 2.0
    assert motion_quality(fixed).min_toe_height >= -0.01


def test_a_foot_well_clear_of_the_floor_turns_with_its_shank(grab_model):
    # A 12/16 reconstruction of bk's third deposit swings its feet high while the fix turns the
    # shank: the ankle kept its foot's world orientation there and took the shank's whole
    # correction on top of its own motion, p99 pop 23.0 -> 29.4 deg/frame.
    _fixed_adds_no_pop_nor_sinks(_reconstruction(grab_model, ("bk", "depositFloorR", 3), {"frame": 12, "dof": 16}))


def test_a_foot_turned_with_its_shank_keeps_its_toe_above_the_floor(mocap_dir):
    # On one reference (the jog's four steps squeezed onto the hop's 22 frames) a 20/26
    # reconstruction of tr's jog swings its feet 12 cm up and low again within a few frames;
    # turned with its shank there, the foot dipped its toe 1.0-1.4 cm below the floor that the
    # foot kept level had cleared.
    _, model = _shared_model(mocap_dir, ("hopBothLegs1hops", "jogLeftCircle4StepsRstart"), "one")
    tensor = model.tensor
    truncated = model.truncate({"frame": 20, "dof": 26})
    cells = [cell for cell in tensor.cells()
             if tuple(tensor.cell_labels(cell).values())[:2] == ("tr", "jogLeftCircle4StepsRstart")]
    fixed = [fix_foot_skate(truncated.reconstruct(cell)) for cell in cells]
    assert min(motion_quality(f).min_toe_height for f in fixed) >= -0.01


def test_a_foot_taking_off_under_a_jogging_body_is_not_held(hop_model):
    # A 6/8 reconstruction of tr's second jog passes its low foot at 1-2.6 m/s under a body
    # going 2-3 m/s, slower than STANCE_SHARE of the body's travel: held as a stance for four
    # frames, the leg swung 5-7 cm a frame back to it and the femur popped 10.8 deg/frame
    # against its own 3.8 (p99 pop 6.7 -> 9.8).  Beyond STANCE_SPEED the foot is taking off.
    _fixed_adds_no_pop_nor_sinks(
        _reconstruction(hop_model, ("tr", "jogLeftCircle4StepsRstart", 2), {"frame": 6, "dof": 8}))


def test_the_knee_rate_limit_matches_its_pairwise_definition_in_linear_memory():
    # The curve a knee's correction is kept within: per frame t, the least of values[s] plus what
    # may be gained from s to t over every frame s (and the greatest from below), taken as
    # running extrema; here against that pairwise table, which needed F x F memory.
    from motion_tensor.physics.contacts.legs import _nearest_within
    rng = np.random.default_rng(7)
    for n_frames in (1, 2, 3, 17, 150):
        values = np.cumsum(rng.normal(size=(n_frames, 2)), axis=0)
        cap, own = rng.uniform(0.0, 0.3, (n_frames - 1, 2)), rng.normal(0.0, 0.1, (n_frames - 1, 2))
        rise = np.concatenate([np.zeros((1, 2)), np.cumsum(cap - own, axis=0)])
        fall = np.concatenate([np.zeros((1, 2)), np.cumsum(cap + own, axis=0)])
        later = np.arange(n_frames)[:, None] > np.arange(n_frames)[None, :]
        room = np.where(later[..., None], rise[:, None] - rise[None, :], fall[None, :] - fall[:, None])
        expected = 0.5 * ((values[None] + room).min(axis=1) + (values[None] - room.transpose(1, 0, 2)).max(axis=1))
        scale = max(np.abs(values).max(), np.abs(rise).max(), np.abs(fall).max())
        # The same sums in another order: a few roundings of numbers of this size apart.
        assert np.allclose(_nearest_within(values, rise, fall), expected, rtol=0, atol=8 * EPS * scale)
