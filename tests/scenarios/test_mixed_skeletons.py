"""Models from clips on different skeletons: CMU walks as ASF/AMC and on iClone's 100-joint BVH rig (issue 14 §4)."""

import io

import numpy as np
import pytest

from motion_tensor import load
from motion_tensor.errors import MotionTensorError
from motion_tensor.preprocess import resample
from motion_tensor.skeleton import Motion, Skeleton
from motion_tensor.tensor import MotionModel, build_tensor, load_model
from rigs import assert_directions_kept

ASF_WALKS = ("02_01", "02_02")
ICLONE_WALKS = ("007_01", "007_02")


def _labelled(motion: Motion, actor: str, repetition: int) -> Motion:
    motion.labels = {"actor": actor, "style": "walk", "repetition": repetition}
    return motion


@pytest.fixture(scope="module")
def walks(mocap_dir):
    asf = [_labelled(load(mocap_dir / "cmu_asfamc" / "02" / f"{name}.amc"), "cmu_asf", k + 1)
           for k, name in enumerate(ASF_WALKS)]
    iclone = [_labelled(load(mocap_dir / "cmu_bvh_iclone" / f"{name}.bvh"), "cmu_iclone", k + 1)
              for k, name in enumerate(ICLONE_WALKS)]
    return asf + iclone


def test_asf_and_iclone_walks_build_one_model_on_the_reference_skeleton(walks):
    tensor = build_tensor(walks)
    reference = walks[0].skeleton
    iclone = walks[2:]
    assert tensor.reference["retargeted"] == {c.name: c.skeleton.names[0] for c in iclone}
    # the two takes come on two layouts of the rig (007_01 keeps iClone's RL_BoneRoot above the hip)
    assert sorted(tensor.reference["bone_maps"]) == sorted(
        f"{c.skeleton.names[0]} ({c.skeleton.n_joints} joints)" for c in iclone)
    assert all("joints paired" in summary for summary in tensor.reference["bone_maps"].values())
    assert tensor.data.shape[1] == 4 * len(reference.rotating_joints()) + 3
    for clip in walks:
        assert not reference.layout_differences(tensor.motion(clip.labels).skeleton)
    assert "retargeted" not in build_tensor(walks[:2]).reference
    model = MotionModel(tensor, ranks={"dof": 8})
    assert np.isfinite(model.e_total()) and model.e_total() > 0.0
    saved = io.BytesIO()
    model.save(saved)
    saved.seek(0)
    assert load_model(saved).tensor.reference["retargeted"] == tensor.reference["retargeted"]


def _equal_lengths(motions, reference):
    n = min(m.n_frames for m in motions)
    return [m[:n] for m in motions]


def test_retargeted_cells_keep_their_sources_limb_directions(walks):
    """Without warping, a cell is its clip as build_tensor retargeted it, at the reference's rate."""
    tensor = build_tensor(walks, align=_equal_lengths, fps=None)
    n = tensor.n_frames
    for clip in walks[2:]:
        cell = tensor.motion(clip.labels)
        assert cell.skeleton is walks[0].skeleton and cell.fps == walks[0].fps
        assert_directions_kept(resample(clip, fps=walks[0].fps)[:n], cell)


def test_a_chosen_skeleton_takes_every_clip_on_another_rig(walks):
    iclone = walks[2].skeleton
    tensor = build_tensor(walks, skeleton=iclone, align=_equal_lengths, fps=None)
    assert set(tensor.reference["retargeted"]) == {*ASF_WALKS, "007_02"}  # 007_02: iClone without RL_BoneRoot
    assert tensor.motion(walks[2].labels).skeleton is iclone  # the chosen rig's own clip: untouched
    for clip in walks[:2]:
        assert_directions_kept(clip[:tensor.n_frames], tensor.motion(clip.labels))


def test_single_skeleton_clips_are_not_touched(walks, mocap_dir):
    asf = [_labelled(load(mocap_dir / "cmu_asfamc" / "02" / f"02_0{k}.amc"), "02", k) for k in (1, 2, 3, 4)]
    for representation in ("quaternion", "euler"):
        default = build_tensor(asf, modes=("actor", "repetition"), representation=representation)
        refusing = build_tensor(asf, modes=("actor", "repetition"), representation=representation,
                                retarget=False)
        assert np.array_equal(default.data, refusing.data)
        assert default.reference == refusing.reference and "retargeted" not in default.reference
        assert all(default.skeletons[k] is s for k, s in enumerate(refusing.skeletons))


def _legless(skeleton: Skeleton) -> Skeleton:
    legs = ("femur", "tibia", "foot", "toes", "hipjoint")
    keep = [j for j, n in enumerate(skeleton.names) if not any(w in n for w in legs)]
    return Skeleton([skeleton.names[j] for j in keep],
                    [keep.index(skeleton.parents[j]) if j else -1 for j in keep],
                    skeleton.offsets[keep], [skeleton.channels[j] for j in keep],
                    {keep.index(j): v for j, v in skeleton.end_sites.items() if j in keep},
                    skeleton.up_axis, axis_rotations=skeleton.axis_rotations[keep],
                    metadata=dict(skeleton.metadata))


def test_a_clip_that_cannot_be_mapped_is_named_with_its_unmapped_landmarks(walks):
    legless = _legless(walks[1].skeleton)
    keep = [walks[1].skeleton.index(n) for n in legless.names]
    clip = walks[1]
    cut = Motion(legless, clip.fps, clip.root_translation, clip.rotations[:, keep], name="02_02_legless",
                 labels=dict(clip.labels))
    with pytest.raises(MotionTensorError) as refused:
        build_tensor([walks[0], cut])
    message = str(refused.value)
    assert "motion '02_02_legless' cannot be retargeted onto the model's skeleton" in message
    assert "landmarks without a partner: " in message
    assert all(landmark in message for landmark in ("left_hip", "left_knee", "right_ankle"))
    with pytest.raises(MotionTensorError, match="motion '007_01' cannot share a tensor with '02_01': "
                                                "joints only in one skeleton"):
        build_tensor(walks, retarget=False)
    with pytest.raises(MotionTensorError, match="skeleton must be a Skeleton"):
        build_tensor(walks, skeleton=walks[0])
