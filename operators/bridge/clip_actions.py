"""Motion <-> Action on an armature MotionTensor made for the motion's skeleton (a clip's, a synthesis').

* **Rotations.** Pose bones are in QUATERNION mode.  Blender composes a pose
  bone as ``M_j = M_parent (B_parent^-1 B_j) Basis_j`` with ``B_j`` the bone's
  rest matrix (its rotation ``R_j`` points the bone's Y axis at its tail).
  Asking ``M_j`` to carry the core's world rotation ``W_j`` through the axis
  change, ``rot(M_j) = A W_j A^T R_j``, gives for every joint (root included)

      ``Basis_j = R_j^T A L_j A^T R_j``,  i.e.  ``q_basis = c_j^* L_j c_j``
      with ``c_j = a^* b_j``,

  where ``L_j`` is the core's local rotation, ``a`` the axis-change quaternion
  and ``b_j`` the bone's rest orientation: one constant per bone, so writing
  and reading keys is a broadcast quaternion product over all frames.
* **Translations.** The root's location is ``R_0^T (A t - h_0)`` (``t`` the
  core's root translation, ``h_0`` the root bone's head); other joints get
  location curves only when the clip animates their offsets, with
  ``R_j^T A (o_j(t) - o_j)``.
* **Actions.** One Action per clip, keyed on every frame (:mod:`.keys`): on the scene's whole frames,
  or a clip's captured frames at their times on the scene's timeline (:func:`.timing.clip_key_frames`);
  read back at the times of its keys, at the rate the Action records.
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import bpy
import numpy as np

from ...motion_tensor.rotations import (
    make_continuous, matrix_to_quat, quat_conjugate, quat_multiply, quat_normalize, quat_to_matrix,
)
from ...motion_tensor.skeleton import Motion, Skeleton
from ..names import FPS_PROPERTY, SKELETON_ID_PROPERTY, TIMING_PROPERTY
from ..scene_change import scene_rate
from .armature import bone_matrices, built_for, from_rest_pose, skeleton_of
from .axes import axis_matrix
from .keys import action_curves, bone_path, sampled, write_curves
from .timing import even_step, key_times, sample_frames, stored_timing

#: Float64 values per block of joints whose rotations are converted together (256 kB, cache sized).
_BLOCK_VALUES = 1 << 15


class _BoneRest(NamedTuple):
    """What keying and reading a motion of ``skeleton`` on an armature MotionTensor made takes from its
    rest pose, per joint in skeleton order (see the module notes)."""

    axes: np.ndarray  # (3, 3) the skeleton's axes in Blender's, :func:`.axes.axis_matrix`
    to_bone: np.ndarray  # (J, 4) c_j = a^* b_j
    rest: np.ndarray  # (J, 3, 3) the bone's rest rotation R_j
    turns: np.ndarray  # (J, 3, 3) c_j^*: q_basis = c^* L c keeps L's w and turns L's vector part by it
    heads: np.ndarray  # (J, 3) the rest joint origins in Blender's axes


def _bone_rest(obj, skeleton: Skeleton) -> _BoneRest:
    """:class:`_BoneRest` of ``obj``'s bones for ``skeleton``'s joints."""
    axes = axis_matrix(skeleton.up_axis)
    bones = obj.data.bones
    rest = bone_matrices(bones)[[bones.find(n) for n in skeleton.names], :3, :3]
    to_bone = quat_multiply(quat_conjugate(matrix_to_quat(axes)), matrix_to_quat(rest))
    return _BoneRest(axes, to_bone, rest, quat_to_matrix(quat_conjugate(to_bone)), skeleton.rest_positions() @ axes.T)


@functools.lru_cache(maxsize=16)
def _channel_layout(names: tuple, animated_offsets: tuple) -> list[tuple[str, int, str]]:
    """(data_path, index, group) of every F-curve a clip of the joints ``names`` gets, in a fixed order;
    made once per skeleton and kept (a slider rewrites the same layout), never changed."""
    layout = []
    for j, name in enumerate(names):
        if j == 0 or animated_offsets[j]:
            layout += [(bone_path(name, "location"), i, name) for i in range(3)]
        layout += [(bone_path(name, "rotation_quaternion"), i, name) for i in range(4)]
    return layout


def _curve_values(motion: Motion, bone_rest: _BoneRest, animated: tuple):
    """The values ``(F,)`` of each F-curve of the clip's :func:`_channel_layout`, in order.

    Rotations are converted a block of joints at a time, as many as fit in
    :data:`_BLOCK_VALUES`: all joints of a short clip (a slider's rewrite
    pays numpy's per-call cost once), one or two of a long one (the
    temporaries stay in cache, and small however long the clip).
    """
    skeleton = motion.skeleton
    axes, _, rest, turns, heads = bone_rest
    per_block = max(1, _BLOCK_VALUES // (4 * motion.n_frames))
    for first in range(0, skeleton.n_joints, per_block):
        joints = slice(first, min(first + per_block, skeleton.n_joints))
        local = motion.rotations[:, joints]  # unit quaternions: Motion normalises them
        basis = np.empty(local.shape)
        basis[..., 0] = local[..., 0]
        for k, turn in enumerate(turns[joints]):  # (F, 3) @ (3, 3) beats a batched product here
            basis[:, k, 1:] = local[:, k, 1:] @ turn.T
        basis = make_continuous(basis, axis=0)
        basis *= np.where(basis[:1, :, :1] < 0, -1.0, 1.0)
        for j in range(joints.start, joints.stop):
            if j == 0:
                yield from ((motion.root_translation @ axes.T - heads[0]) @ rest[0]).T
            elif animated[j]:
                # R_j^T A (o_j(t) - o_j)
                yield from rest[j].T @ axes @ (motion.offsets[:, j] - skeleton.offsets[j]).T
            yield from basis[:, j - first].T


def write_action(obj, motion: Motion, action=None, name: str | None = None, progress=None, frames=None):
    """Key ``motion`` on the armature ``obj`` (made for its skeleton) and assign the Action.

    Parameters
    ----------
    obj : bpy.types.Object
        An armature from :func:`.armature.create_armature` for an interchangeable skeleton.
    motion : Motion
    action : bpy.types.Action, optional
        Rewrite this Action instead of making a new one.  When it already
        holds this layout (e.g. a slider rewriting the same synthesized
        clip) its F-curves are kept and their keys overwritten in place (added
        or removed when the frame count changed), the fast path
        (:func:`.keys.write_curves`); what the armature's rest pose gives is
        worked out once per rest pose (:func:`.armature.from_rest_pose`).
    name : str, optional
        Name of a new Action (default ``motion.name``).
    progress : callable, optional
        Called after each F-curve with the fraction of them written, (0, 1]
        (e.g. to drive ``window_manager.progress_update`` on long clips).
    frames : numpy.ndarray, optional
        The scene frame of each of the motion's frames, increasing, fractional or not (an imported
        clip's at its own rate, :func:`.timing.clip_key_frames`); default ``1 .. F``.

    Returns
    -------
    bpy.types.Action
        Keyed on ``frames`` (linear), with a manual frame range (first key to last) and fake user
        (clips must outlive being unassigned), assigned to ``obj``; it records ``motion.fps``.
    """
    skeleton = motion.skeleton
    if not built_for(obj, skeleton):  # the armature's stamp, which the rest-pose key does not hold
        raise ValueError(f"armature {obj.name!r} was not built for the skeleton of motion {motion.name!r}")
    bone_rest = from_rest_pose(obj, _bone_rest, skeleton)
    # location curves: the root's, and those of joints whose offset the clip moves
    animated = np.zeros(skeleton.n_joints, dtype=bool)
    animated[0] = True
    if motion.offsets is not None:
        animated[1:] = np.abs(motion.offsets[:, 1:] - skeleton.offsets[1:]).max(axis=(0, 2)) > 1e-9
    animated = tuple(animated.tolist())
    layout = _channel_layout(tuple(skeleton.names), animated)
    action = write_curves(obj, action, name or motion.name or "motion", layout,
                          _curve_values(motion, bone_rest, animated), motion.n_frames, progress, frames)
    action[FPS_PROPERTY] = motion.fps
    action[SKELETON_ID_PROPERTY] = obj.data[SKELETON_ID_PROPERTY]  # the skeleton's: built for it
    # a retimed motion's timing, so that reading the Action knows which source frame each key plays
    # (e.g. a timing blend's contacts); a stale one dropped
    timing = motion.metadata.get("timing")
    if timing is not None:
        action[TIMING_PROPERTY] = {"duration": timing.duration, "frame_positions": timing.frame_positions.tolist()}
    elif TIMING_PROPERTY in action:
        del action[TIMING_PROPERTY]
    return action


def motion_from_action(obj, action=None, name: str | None = None) -> Motion:
    """The Motion an Action poses on an armature made by :func:`.armature.create_armature`.

    F-curves are read in bulk at the times of their keys (:func:`.timing.sample_frames`): the keys
    :func:`write_action` writes, whole frames or a clip's captured frames at their fractional times,
    each read as it is; keys edited out of even spacing are sampled on the whole frames between the
    first and the last, as Blender plays them.  Channels without a curve keep the rest pose.  Joint
    positions then follow from the core's forward kinematics.  The rate is the one the Action records
    (:data:`~..names.FPS_PROPERTY`: a clip's own, whatever the scene's rate became since; default the
    scene's rate over the key spacing; the scene's for keys read on whole frames), and a retimed
    motion's ``metadata["timing"]`` comes back while the key count is the one written.

    Parameters
    ----------
    obj : bpy.types.Object
    action : bpy.types.Action, optional
        Default: the Action assigned to ``obj``.
    name : str, optional
        Default: the Action's name.
    """
    skeleton = skeleton_of(obj)
    action, curves, _ = action_curves(obj, action)
    times = key_times(curves.values())
    if not len(times):
        raise ValueError(f"action {action.name!r} has no keys on the bones of {obj.name!r}")
    frames, step = sample_frames(times)
    # read on its keys (even, or one): the rate the Action records; else at the scene's, as it plays
    recorded = float(action.get(FPS_PROPERTY, 0.0))
    on_keys = len(times) == 1 or even_step(times) is not None
    fps = recorded if recorded and on_keys else scene_rate(bpy.context.scene) / step
    n_frames, n_joints = len(frames), skeleton.n_joints
    axes, to_bone, rest, _, heads = _bone_rest(obj, skeleton)  # a skeleton read anew: nothing to keep
    basis = np.tile([1.0, 0.0, 0.0, 0.0], (n_frames, n_joints, 1))
    locations = np.zeros((n_frames, n_joints, 3))
    has_location = np.zeros(n_joints, dtype=bool)
    for j, bone in enumerate(skeleton.names):
        quaternion = sampled(curves, frames, bone_path(bone, "rotation_quaternion"), 4, [1.0, 0.0, 0.0, 0.0])
        if quaternion is not None:
            basis[:, j] = quaternion
        location = sampled(curves, frames, bone_path(bone, "location"), 3, [0.0, 0.0, 0.0])
        if location is not None:
            locations[:, j] = location
            has_location[j] = True
    local = quat_multiply(quat_multiply(to_bone, quat_normalize(basis)), quat_conjugate(to_bone))
    # inverse of the root location R_0^T (A t - h_0), taking the head from the exact skeleton
    root_translation = (heads[0] + locations[:, 0] @ rest[0].T) @ axes
    offsets = None
    if np.any(has_location[1:]):
        # inverse of R_j^T A (o_j(t) - o_j)
        offsets = skeleton.offsets + np.einsum("cb,jba,fja->fjc", axes.T, rest, locations)
        offsets[:, 0] = skeleton.offsets[0]
    timing = stored_timing(action, n_frames)
    return Motion(skeleton, fps=fps, root_translation=root_translation, rotations=local,
                  name=name or action.name, offsets=offsets, metadata={} if timing is None else {"timing": timing})

