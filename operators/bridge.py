"""Core Motions <-> Blender armatures and Actions: the one place that converts.

Conventions on the Blender side
-------------------------------
* **Axes.** Y-up files become Blender Z-up with io_anim_bvh's default mapping
  (forward -Z, up Y): ``(x, y, z) -> (x, -z, y)``, i.e. the rotation ``A`` of
  +90 degrees about X.  Z-up skeletons are taken as they are.  Units stay metres.
* **Bones.** One bone per joint, named after it; heads at the rest joint
  origins, tails at the child (the mean of the children's heads for branching
  joints) or at the end site.  The rest pose is the skeleton's rest pose.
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
* **Actions.** One Action per clip, keyed on every frame from frame 1 with
  linear interpolation, written in bulk: a new F-curve's keys are its sample
  points (one raw ``foreach_set``) turned into keyframes by Blender
  (``convert_to_keyframes``); rewriting the same layout sets ``co`` in
  place.  Blender 4.4+ actions are slotted: every clip uses the slot
  :data:`SLOT_NAME`, so assigning another clip's Action to an armature picks
  its slot by itself.  Blender 4.2 gets legacy ``Action.fcurves``.
* **Rates.** Every motion is keyed at the scene's frame rate
  (:func:`at_scene_rate`), so that it plays at its speed there; the Action
  records the rate (:data:`FPS_PROPERTY`) and, for a retimed motion, which
  source frame each key plays (:data:`TIMING_PROPERTY`), which
  :func:`motion_from_action` gives back.
* **Armatures remember their skeleton** (a JSON custom property on the
  Armature data), which makes Action -> Motion exact and lets importers reuse
  one armature per distinct skeleton.
"""

from __future__ import annotations

import hashlib
import json

import bpy
import numpy as np

from ..motion_tensor.rotations import (
    euler_to_quat, make_continuous, matrix_to_quat, quat_conjugate, quat_multiply, quat_normalize, quat_to_euler,
    quat_to_matrix,
)
from ..motion_tensor.preprocess import Timing
from ..motion_tensor.skeleton import Motion, Skeleton

__all__ = [
    "SLOT_NAME", "SKELETON_PROPERTY", "SKELETON_ID_PROPERTY", "FPS_PROPERTY", "TIMING_PROPERTY",
    "WEIGHTS_PROPERTY", "axis_matrix", "skeleton_fingerprint", "skeleton_to_json", "skeleton_from_json",
    "find_armature", "create_armature", "skeleton_of", "is_motion_tensor_armature",
    "write_action", "write_object_curves", "motion_from_action", "action_channels", "make_fcurve", "rewrite_keys",
    "scene_rate", "at_scene_rate", "set_scene_timing", "to_blender_space", "overwrite_action_values",
    "rig_skeleton", "write_rig_action", "rig_motion_from_action", "y_up_skeleton",
]

#: Name of the one action slot every clip uses (its identifier is ``"OB" + SLOT_NAME``).
SLOT_NAME = "MotionTensor"
#: Armature-data custom property holding the skeleton as JSON.
SKELETON_PROPERTY = "motion_tensor_skeleton"
#: Armature-data and Action custom property holding :func:`skeleton_fingerprint`.
SKELETON_ID_PROPERTY = "motion_tensor_skeleton_id"
#: Action custom property holding the clip's frames per second.
FPS_PROPERTY = "motion_tensor_fps"
#: Action custom property holding a retimed motion's ``metadata["timing"]`` (which source frame each key plays).
TIMING_PROPERTY = "motion_tensor_timing"
#: Action custom property holding a synthesis' weights as JSON, ``{mode: {label: weight}}``.
WEIGHTS_PROPERTY = "motion_tensor_weights"

FRAME_START = 1
_SLOTTED_ACTIONS = bpy.app.version >= (4, 4, 0)
_Y_UP_TO_Z_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
#: Float64 values per block of joints whose rotations are converted together (256 kB, cache sized).
_BLOCK_VALUES = 1 << 15
_LINEAR = bpy.types.Keyframe.bl_rna.properties["interpolation"].enum_items["LINEAR"].value
_AUTO_SMOOTHING = {item.identifier: item.value for item in
                   bpy.types.FCurve.bl_rna.properties["auto_smoothing"].enum_items}
_QUATERNION = bpy.types.PoseBone.bl_rna.properties["rotation_mode"].enum_items["QUATERNION"].value


def axis_matrix(up_axis: str) -> np.ndarray:
    """The rotation ``A`` (3, 3) from a skeleton's axes to Blender's Z-up axes."""
    return _Y_UP_TO_Z_UP if up_axis == "y" else np.eye(3)


def to_blender_space(points: np.ndarray, up_axis: str) -> np.ndarray:
    """Points ``(..., 3)`` in a skeleton's axes, in Blender's axes (metres both)."""
    return np.asarray(points, dtype=float) @ axis_matrix(up_axis).T


# --- skeleton <-> armature -------------------------------------------------------------------

def skeleton_to_json(skeleton: Skeleton) -> str:
    """The skeleton as the JSON string armatures store (:meth:`Skeleton.to_dict`)."""
    return json.dumps(skeleton.to_dict(), sort_keys=True)


def skeleton_from_json(text: str) -> Skeleton:
    """Inverse of :func:`skeleton_to_json`.

    Also reads what armatures saved before :meth:`Skeleton.to_dict` existed:
    the same fields without ``version``, metadata values JSON lacked as strings.
    """
    return Skeleton.from_dict(json.loads(text))


def skeleton_fingerprint(skeleton: Skeleton) -> str:
    """A digest of what makes two skeletons interchangeable: names, tree, offsets, channels, axes."""
    key = json.dumps({
        "names": list(skeleton.names),
        "parents": skeleton.parents.tolist(),
        "offsets": np.round(skeleton.offsets, 6).tolist(),
        "channels": [list(c) for c in skeleton.channels],
        "end_sites": {str(k): np.round(v, 6).tolist() for k, v in sorted(skeleton.end_sites.items())},
        "up_axis": skeleton.up_axis,
        "axis_rotations": np.round(skeleton.axis_rotations, 6).tolist(),
    }, sort_keys=True)
    return hashlib.sha1(key.encode()).hexdigest()


def is_motion_tensor_armature(obj) -> bool:
    """Whether ``obj`` is an armature object made by :func:`create_armature`."""
    return obj is not None and obj.type == 'ARMATURE' and SKELETON_PROPERTY in obj.data


def find_armature(skeleton: Skeleton, objects=None):
    """An existing armature object built from an interchangeable skeleton, or ``None``."""
    fingerprint = skeleton_fingerprint(skeleton)
    for obj in (bpy.data.objects if objects is None else objects):
        if is_motion_tensor_armature(obj) and obj.data.get(SKELETON_ID_PROPERTY) == fingerprint:
            return obj
    return None


def skeleton_of(obj) -> Skeleton:
    """The skeleton an armature object made by :func:`create_armature` was built from."""
    if not is_motion_tensor_armature(obj):
        raise ValueError(f"object {getattr(obj, 'name', obj)!r} is not an armature made by "
                         "MotionTensor (it has no stored skeleton)")
    return skeleton_from_json(obj.data[SKELETON_PROPERTY])


def _bone_tails(skeleton: Skeleton, heads: np.ndarray) -> np.ndarray:
    """Tails: the child's head, the children's mean, the end site, or a stub along the parent."""
    n_joints = skeleton.n_joints
    parents = skeleton.parents
    has_parent = parents >= 0
    child_sums = np.zeros_like(heads)
    np.add.at(child_sums, parents[has_parent], heads[has_parent])
    n_children = np.bincount(parents[has_parent], minlength=n_joints)
    tails = heads.copy()
    branching = n_children > 0
    tails[branching] = child_sums[branching] / n_children[branching, None]
    leaves = [j for j in skeleton.end_sites if not branching[j]]
    if leaves:
        ends = np.array([skeleton.end_sites[j] for j in leaves], dtype=float)
        tails[leaves] = heads[leaves] + to_blender_space(ends, skeleton.up_axis)
    lengths = np.linalg.norm(tails - heads, axis=1)
    short = np.flatnonzero(lengths < 1e-4)
    if len(short):
        # Blender deletes zero-length bones: these get a stub along their parent's bone
        # (parents precede children, so a stub parent's direction is known in time).
        offset_lengths = np.linalg.norm(skeleton.offsets[1:], axis=1)
        stub = 0.25 * float(np.mean(offset_lengths[offset_lengths > 1e-6])) \
            if np.any(offset_lengths > 1e-6) else 0.1
        directions = (tails - heads) / np.maximum(lengths, 1e-300)[:, None]
        for j in short:
            direction = directions[parents[j]] if parents[j] >= 0 else np.zeros(3)
            if not np.any(direction):
                direction = np.array([0.0, 0.0, 1.0])
            directions[j] = direction
            tails[j] = heads[j] + stub * direction
    return tails


def create_armature(context, skeleton: Skeleton, name: str):
    """A new armature object for ``skeleton``, linked to the active collection and made active.

    Leaves the object in Object mode with pose bones in QUATERNION mode.  The
    caller owns the result (removing the object and its data undoes it all).
    """
    if context.mode != 'OBJECT' and context.object is not None:
        bpy.ops.object.mode_set(mode='OBJECT')
    armature = bpy.data.armatures.new(name)
    obj = bpy.data.objects.new(name, armature)
    try:
        (context.collection or context.scene.collection).objects.link(obj)
        for other in context.view_layer.objects:
            other.select_set(False)
        context.view_layer.objects.active = obj
        obj.select_set(True)
        heads = to_blender_space(skeleton.rest_positions(), skeleton.up_axis)
        tails = _bone_tails(skeleton, heads)
        bpy.ops.object.mode_set(mode='EDIT')
        try:
            edit_bones = [armature.edit_bones.new(n) for n in skeleton.names]  # roll 0
            armature.edit_bones.foreach_set("head", heads.astype(np.float32).ravel())
            armature.edit_bones.foreach_set("tail", tails.astype(np.float32).ravel())
            for bone, parent in zip(edit_bones, skeleton.parents):
                if parent >= 0:
                    bone.parent = edit_bones[parent]
        finally:
            bpy.ops.object.mode_set(mode='OBJECT')
        if [b.name for b in armature.bones] != list(skeleton.names):
            raise ValueError(f"armature {name!r}: Blender renamed bones (joint names must be unique "
                             "and at most 63 bytes)")
        obj.pose.bones.foreach_set("rotation_mode", np.full(len(obj.pose.bones), _QUATERNION, np.int32))
        armature[SKELETON_PROPERTY] = skeleton_to_json(skeleton)
        armature[SKELETON_ID_PROPERTY] = skeleton_fingerprint(skeleton)
    except BaseException:
        bpy.data.objects.remove(obj)
        bpy.data.armatures.remove(armature)
        raise
    return obj


def _rest_frames(obj, skeleton: Skeleton) -> tuple[np.ndarray, np.ndarray]:
    """Per joint: ``c_j = a^* b_j`` (4,) and the rest rotation matrix ``R_j`` (3, 3), skeleton order."""
    bones = obj.data.bones
    flat = np.empty(len(bones) * 16, dtype=np.float32)
    bones.foreach_get("matrix_local", flat)
    # foreach_get flattens matrices column by column
    rest = flat.reshape(-1, 4, 4).transpose(0, 2, 1)[:, :3, :3].astype(float)
    order = [bones.find(n) for n in skeleton.names]
    rest = rest[order]
    rest_quats = matrix_to_quat(rest)
    axis_quat = matrix_to_quat(axis_matrix(skeleton.up_axis))
    return quat_multiply(quat_conjugate(axis_quat), rest_quats), rest


# --- F-curves ---------------------------------------------------------------------------------

def action_channels(action, create: bool = False):
    """Where ``action``'s F-curves live: its :data:`SLOT_NAME` channelbag (4.4+) or the action.

    Returns ``(channels, slot)``: ``channels`` has ``fcurves`` (and ``groups``);
    ``slot`` is ``None`` on legacy actions.  With ``create=False`` a slotted
    action without that slot gives ``(None, None)``.
    """
    if not _SLOTTED_ACTIONS:
        return action, None
    slot = next((s for s in action.slots if s.name_display == SLOT_NAME), None)
    if slot is None:
        if not create:
            return None, None
        slot = action.slots.new(id_type='OBJECT', name=SLOT_NAME)
    if not action.layers:
        if not create:
            return None, slot
        action.layers.new("Layer")
    layer = action.layers[0]
    if not layer.strips:
        if not create:
            return None, slot
        layer.strips.new(type='KEYFRAME')
    return layer.strips[0].channelbag(slot, ensure=create), slot


def make_fcurve(channels, data_path: str, index: int, group_name: str, keys: np.ndarray):
    """A new F-curve holding ``keys`` (N, 2) = (frame, value), linear, written in bulk.

    ``channels`` is an Action (legacy) or a channelbag (see :func:`action_channels`).
    The frames must be the whole frames ``keys[0, 0]`` to ``keys[0, 0] + N - 1``
    (see :func:`_new_linear_fcurve`).
    """
    fcurve = _new_linear_fcurve(channels, data_path, index, group_name, keys)
    settings = np.empty(len(channels.fcurves), dtype=np.int32)
    channels.fcurves.foreach_get("auto_smoothing", settings)
    position = [fc.as_pointer() for fc in channels.fcurves].index(fcurve.as_pointer())
    settings[position] = _AUTO_SMOOTHING[bpy.context.preferences.edit.fcurve_new_auto_smoothing]
    channels.fcurves.foreach_set("auto_smoothing", settings)  # no update: handles stay as made
    return fcurve


def _new_linear_fcurve(channels, data_path: str, index: int, group_name: str, keys: np.ndarray):
    """:func:`make_fcurve`'s curve, left with auto-smoothing ``'NONE'``.

    The keys are written as the curve's sample points, in one raw copy, and
    Blender's ``convert_to_keyframes`` makes them linear keyframes on the
    whole frames from ``keys[0, 0]`` and computes their handles, in C.
    Auto-smoothing only shapes Bezier handles and is the costly part of the
    conversion: callers set the curves' own setting back afterwards with
    ``foreach_set`` (no update, so the handles stay as made), which later
    edits then use.
    """
    start = int(keys[0, 0]) if len(keys) else FRAME_START
    if not np.array_equal(keys[:, 0], start + np.arange(len(keys))):
        raise ValueError(f"F-curve {data_path}[{index}]: key frames must be the whole frames "
                         f"{start}, {start + 1}, ... in order")
    if _SLOTTED_ACTIONS:
        fcurve = channels.fcurves.new(data_path, index=index)
        group = channels.groups.get(group_name) or channels.groups.new(group_name)
        fcurve.group = group
    else:
        fcurve = channels.fcurves.new(data_path, index=index, action_group=group_name)
    fcurve.auto_smoothing = 'NONE'
    if len(keys):
        fcurve.keyframe_points.add(1)  # convert_to_samples samples the keyframes there are
        fcurve.convert_to_samples(start, start + len(keys))
        fcurve.sampled_points.foreach_set("co", np.ascontiguousarray(keys, dtype=np.float32).ravel())
        fcurve.convert_to_keyframes(start, start + len(keys))
    return fcurve


def _resize_keys(fcurve, n_keys: int) -> None:
    """Give ``fcurve`` ``n_keys`` keyframes (values left for :func:`_fill_keys`)."""
    points = fcurve.keyframe_points
    if len(points) > n_keys:
        points.clear()  # one C call; removing the surplus one by one costs a call per key
    if len(points) < n_keys:
        points.add(n_keys - len(points))


def _fill_keys(fcurve, keys: np.ndarray) -> None:
    """``keys`` (N, 2), frames increasing, as the N keys ``fcurve`` has, linear.

    No ``fcurve.update()``: with frames in order it would only recompute the
    Bezier handles, which linear keys do not use and Blender's editors
    recompute when they make keys Bezier or move them.
    """
    points = fcurve.keyframe_points
    points.foreach_set("co", np.ascontiguousarray(keys, dtype=np.float32).ravel())
    points.foreach_set("interpolation", np.full(len(keys), _LINEAR, dtype=np.int32))


def rewrite_keys(fcurve, keys: np.ndarray) -> None:
    """``keys`` (N, 2), frames increasing, as ``fcurve``'s N linear keys, in place (e.g. every slider move)."""
    _resize_keys(fcurve, len(keys))
    _fill_keys(fcurve, keys)


def _motion_curves(channels, layout) -> list:
    """The channels' F-curves but custom-property curves keyed after a bone ``layout``'s (a synthesis'
    estimated error on its target), which rewriting the motion in place keeps."""
    fcurves = list(channels.fcurves)
    extra = fcurves[len(layout):]
    if all(fc.data_path.startswith('["') for fc in extra) and not any(p.startswith('["') for p, _, _ in layout):
        return fcurves[:len(layout)]
    return fcurves


def _bone_path(name: str, prop: str) -> str:
    return f'pose.bones["{bpy.utils.escape_identifier(name)}"].{prop}'


def _channel_layout(skeleton: Skeleton, animated_offsets: np.ndarray) -> list[tuple[str, int, str]]:
    """(data_path, index, group) of every F-curve a clip gets, in a fixed order."""
    layout = []
    for j, name in enumerate(skeleton.names):
        if j == 0 or animated_offsets[j]:
            layout += [(_bone_path(name, "location"), i, name) for i in range(3)]
        layout += [(_bone_path(name, "rotation_quaternion"), i, name) for i in range(4)]
    return layout


def _animated_offsets(motion: Motion) -> np.ndarray:
    """Per joint, whether it gets location curves: the root, and joints whose offset the clip moves."""
    skeleton = motion.skeleton
    animated = np.zeros(skeleton.n_joints, dtype=bool)
    animated[0] = True
    if motion.offsets is not None:
        for j in range(1, skeleton.n_joints):
            animated[j] = np.abs(motion.offsets[:, j] - skeleton.offsets[j]).max() > 1e-9
    return animated


def _curve_values(motion: Motion, obj, animated: np.ndarray):
    """The values ``(F,)`` of each F-curve of ``_channel_layout(motion.skeleton, animated)``, in order.

    Rotations are converted a block of joints at a time, as many as fit in
    :data:`_BLOCK_VALUES`: all joints of a short clip (a slider's rewrite
    pays numpy's per-call cost once), one or two of a long one (the
    temporaries stay in cache, and small however long the clip).
    """
    skeleton = motion.skeleton
    to_bone, rest = _rest_frames(obj, skeleton)
    axes = axis_matrix(skeleton.up_axis)
    # q_basis = c^* L c keeps L's w and turns L's vector part by c^*
    turns = quat_to_matrix(quat_conjugate(to_bone))
    heads = to_blender_space(skeleton.rest_positions(), skeleton.up_axis)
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
                yield from ((to_blender_space(motion.root_translation, skeleton.up_axis) - heads[0])
                            @ rest[0]).T
            elif animated[j]:
                # R_j^T A (o_j(t) - o_j)
                yield from rest[j].T @ axes @ (motion.offsets[:, j] - skeleton.offsets[j]).T
            yield from basis[:, j - first].T


def write_action(obj, motion: Motion, action=None, name: str | None = None, progress=None):
    """Key ``motion`` on the armature ``obj`` (made for its skeleton) and assign the Action.

    Parameters
    ----------
    obj : bpy.types.Object
        An armature from :func:`create_armature` for an interchangeable skeleton.
    motion : Motion
    action : bpy.types.Action, optional
        Rewrite this Action instead of making a new one.  When it already
        holds this layout (e.g. a slider rewriting the same synthesized
        clip) its F-curves are kept and their keys overwritten in place (added
        or removed when the frame count changed), the fast path.
    name : str, optional
        Name of a new Action (default ``motion.name``).
    progress : callable, optional
        Called after each F-curve with the fraction of them written, (0, 1]
        (e.g. to drive ``window_manager.progress_update`` on long clips).

    Returns
    -------
    bpy.types.Action
        Keyed on frames ``1 .. F``, with a manual frame range and fake user
        (clips must outlive being unassigned), assigned to ``obj``.
    """
    fingerprint = skeleton_fingerprint(motion.skeleton)
    if obj.data.get(SKELETON_ID_PROPERTY) != fingerprint:
        raise ValueError(f"armature {obj.name!r} was not built for the skeleton of motion "
                         f"{motion.name!r}")
    animated = _animated_offsets(motion)
    action = _write_curves(obj, action, name or motion.name or "motion",
                           _channel_layout(motion.skeleton, animated),
                           _curve_values(motion, obj, animated), motion.n_frames, progress)
    action[FPS_PROPERTY] = motion.fps
    action[SKELETON_ID_PROPERTY] = fingerprint
    _store_timing(action, motion)
    return action


def _store_timing(action, motion: Motion) -> None:
    """Keep a retimed motion's timing on its Action (:data:`TIMING_PROPERTY`), or drop a stale one, so that
    :func:`motion_from_action` knows which source frame each key plays (e.g. a timing blend's contacts)."""
    timing = motion.metadata.get("timing")
    if timing is not None:
        action[TIMING_PROPERTY] = {"duration": timing.duration, "frame_positions": timing.frame_positions.tolist()}
    elif TIMING_PROPERTY in action:
        del action[TIMING_PROPERTY]


def write_object_curves(obj, curves, fps: float, action=None, name: str | None = None):
    """Key arbitrary properties of any object (e.g. an Empty's location and custom properties).

    Parameters
    ----------
    obj : bpy.types.Object
    curves : list of (data_path, index, group, values (F,))
        One F-curve each, keyed on frames ``1 .. F``.
    fps : float
        Stored on the Action like :func:`write_action` does.
    action, name
        As in :func:`write_action`.

    Returns
    -------
    bpy.types.Action
    """
    layout = [(path, index, group) for path, index, group, _ in curves]
    values = [np.asarray(v, dtype=float) for *_, v in curves]
    action = _write_curves(obj, action, name or obj.name, layout, values, len(values[0]))
    action[FPS_PROPERTY] = fps
    return action


def _write_curves(obj, action, name: str, layout, values, n_frames: int, progress=None):
    """Key ``values`` (an ``(F,)`` array per F-curve of ``layout``) on ``action`` (new when ``None``).

    Each curve's keys go through one float32 (F, 2) buffer whose frame column
    is written once.  Assigns the Action to ``obj``.
    """
    keys = np.empty((n_frames, 2), dtype=np.float32)
    keys[:, 0] = FRAME_START + np.arange(n_frames)
    created = action is None
    if created:
        action = bpy.data.actions.new(name)
        action.use_fake_user = True
        if not _SLOTTED_ACTIONS:
            action.id_root = 'OBJECT'
    try:
        channels, slot = action_channels(action, create=True)
        # Same curves with another key count (a timing blend's duration moving with a slider): keep
        # the curves and resize their keys, rather than remake every curve and group.
        fcurves = _motion_curves(channels, layout)
        in_place = [(fc.data_path, fc.array_index) for fc in fcurves] == [(p, i) for p, i, _ in layout]
        if not in_place:
            channels.fcurves.clear()
            for group in list(channels.groups):
                channels.groups.remove(group)
        for done, ((path, index, group), curve_values) in enumerate(zip(layout, values), 1):
            keys[:, 1] = curve_values
            if in_place:
                _resize_keys(fcurves[done - 1], n_frames)
                _fill_keys(fcurves[done - 1], keys)
            else:
                _new_linear_fcurve(channels, path, index, group, keys)
            if progress is not None:
                progress(done / len(layout))
        if not in_place:  # the channels hold only the new curves: give them the user's smoothing
            smoothing = _AUTO_SMOOTHING[bpy.context.preferences.edit.fcurve_new_auto_smoothing]
            channels.fcurves.foreach_set("auto_smoothing", np.full(len(layout), smoothing, np.int32))
        action.use_frame_range = True
        action.frame_start = FRAME_START
        action.frame_end = FRAME_START + max(n_frames - 1, 1)
        animation = obj.animation_data or obj.animation_data_create()
        animation.action = action
        if slot is not None:
            animation.action_slot = slot
    except BaseException:
        if created:
            bpy.data.actions.remove(action)
        raise
    return action


def overwrite_action_values(obj, motion: Motion, action) -> bool:
    """Overwrite the key values of an Action :func:`write_action` keyed for the same layout, in place.

    The fast path of a slider: one ``foreach_set('co')`` per F-curve, frames
    and linear interpolation left as they are, no curve made or removed.
    Returns ``False`` (and changes nothing) when the Action's F-curves do not
    hold this motion's layout and frame count; :func:`write_action` then
    rewrites it in full.
    """
    if obj.data.get(SKELETON_ID_PROPERTY) != skeleton_fingerprint(motion.skeleton):
        raise ValueError(f"armature {obj.name!r} was not built for the skeleton of motion "
                         f"{motion.name!r}")
    channels, _ = action_channels(action)
    if channels is None:
        return False
    animated = _animated_offsets(motion)
    layout = _channel_layout(motion.skeleton, animated)
    fcurves = _motion_curves(channels, layout)
    n_frames = motion.n_frames
    if len(fcurves) != len(layout) or any(
            (fc.data_path, fc.array_index, len(fc.keyframe_points)) != (path, index, n_frames)
            for fc, (path, index, _) in zip(fcurves, layout)):
        return False
    keys = np.empty((n_frames, 2), dtype=np.float32)
    keys[:, 0] = FRAME_START + np.arange(n_frames)
    for fcurve, curve_values in zip(fcurves, _curve_values(motion, obj, animated)):
        keys[:, 1] = curve_values
        fcurve.keyframe_points.foreach_set("co", keys.ravel())
    _store_timing(action, motion)
    # foreach_set bypasses RNA updates: tag the Action's animation so every user re-evaluates
    # (tagging the object instead is not reliable on Blender 4.2).
    action.update_tag(refresh={'TIME'})
    return True


def scene_rate(scene) -> float:
    """The scene's frame rate, ``render.fps / render.fps_base``."""
    return scene.render.fps / scene.render.fps_base


def at_scene_rate(motion: Motion, scene) -> Motion:
    """``motion`` resampled to the scene's frame rate by the core, so that its keys play at its speed, or
    ``motion`` itself when keying its frames at the scene's rate would move none of them by half a frame:
    a BVH's Frame Time has 6-7 digits (0.033333 reads as 30.0003 fps), and resampling such a clip would
    only blur its keys.  A retimed motion's frame positions are composed by the resampling."""
    from ..motion_tensor.preprocess import resample
    fps = scene_rate(scene)
    if (motion.n_frames - 1) * abs(fps / motion.fps - 1.0) < 0.5:
        return motion
    return resample(motion, fps=fps)


def set_scene_timing(scene, fps: float | None, n_frames: int | None) -> None:
    """Scene frame rate (``render.fps / render.fps_base``) and frame range ``1 .. n_frames``; None
    keeps either."""
    if fps is not None:
        scene.render.fps = max(1, int(round(fps)))
        scene.render.fps_base = scene.render.fps / fps
    if n_frames is not None:
        scene.frame_start = FRAME_START
        scene.frame_end = FRAME_START + max(n_frames - 1, 1)


# --- Action -> Motion ---------------------------------------------------------------------------

def _sampled(curves: dict, frames: np.ndarray, path: str, size: int, default) -> np.ndarray | None:
    """``(F, size)`` values of the F-curves ``(path, 0 .. size-1)`` at ``frames`` (linear between keys,
    ``default`` where a component has no curve), or None when none of them exists."""
    found = [curves.get((path, i)) for i in range(size)]
    if not any(found):
        return None
    out = np.repeat(np.asarray(default, dtype=float)[None], len(frames), axis=0)
    for i, fcurve in enumerate(found):
        if fcurve is not None and len(fcurve.keyframe_points):
            co = np.empty(2 * len(fcurve.keyframe_points), dtype=np.float32)
            fcurve.keyframe_points.foreach_get("co", co)
            out[:, i] = np.interp(frames, co[0::2], co[1::2])
    return out


def _action_curves(obj, action) -> tuple[object, dict, np.ndarray]:
    """``(action, {(data_path, index): F-curve}, whole frames of its range)``; default: ``obj``'s."""
    if action is None:
        action = obj.animation_data.action if obj.animation_data else None
        if action is None:
            raise ValueError(f"armature {obj.name!r} has no Action assigned")
    channels, _ = action_channels(action)
    curves = {} if channels is None else {(fc.data_path, fc.array_index): fc for fc in channels.fcurves}
    if not curves:
        raise ValueError(f"action {action.name!r} has no F-curves for slot {SLOT_NAME!r}")
    start, end = action.frame_range
    return action, curves, np.arange(int(round(start)), int(round(end)) + 1, dtype=float)


def motion_from_action(obj, action=None, name: str | None = None) -> Motion:
    """The Motion an Action poses on an armature made by :func:`create_armature`.

    F-curves are read in bulk and sampled at the whole frames of the Action's
    frame range (linearly between keys, which is exact for the keys
    :func:`write_action` writes); channels without a curve keep the rest pose.
    Joint positions then follow from the core's forward kinematics.  The rate
    is the Action's :data:`FPS_PROPERTY` (default the scene's), and a retimed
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
    action, curves, frames = _action_curves(obj, action)
    n_frames, n_joints = len(frames), skeleton.n_joints

    def sample(path: str, size: int, default) -> np.ndarray | None:
        return _sampled(curves, frames, path, size, default)

    to_bone, rest = _rest_frames(obj, skeleton)
    axes = axis_matrix(skeleton.up_axis)
    basis = np.tile([1.0, 0.0, 0.0, 0.0], (n_frames, n_joints, 1))
    locations = np.zeros((n_frames, n_joints, 3))
    has_location = np.zeros(n_joints, dtype=bool)
    for j, bone in enumerate(skeleton.names):
        quaternion = sample(_bone_path(bone, "rotation_quaternion"), 4, [1.0, 0.0, 0.0, 0.0])
        if quaternion is not None:
            basis[:, j] = quaternion
        location = sample(_bone_path(bone, "location"), 3, [0.0, 0.0, 0.0])
        if location is not None:
            locations[:, j] = location
            has_location[j] = True
    local = quat_multiply(quat_multiply(to_bone, quat_normalize(basis)), quat_conjugate(to_bone))
    # inverse of the root location R_0^T (A t - h_0), taking the head from the exact skeleton
    heads = to_blender_space(skeleton.rest_positions(), skeleton.up_axis)
    root_translation = (heads[0] + locations[:, 0] @ rest[0].T) @ axes
    offsets = None
    if np.any(has_location[1:]):
        # inverse of R_j^T A (o_j(t) - o_j)
        offsets = skeleton.offsets + np.einsum("cb,jba,fja->fjc", axes.T, rest, locations)
        offsets[:, 0] = skeleton.offsets[0]
    fps = float(action.get(FPS_PROPERTY, 0.0)) or scene_rate(bpy.context.scene)
    timing = action.get(TIMING_PROPERTY)
    metadata = {}
    if timing is not None and len(timing["frame_positions"]) == n_frames:  # not when the keys were edited
        metadata["timing"] = Timing(timing["duration"], np.array(timing["frame_positions"], dtype=float))
    return Motion(skeleton, fps=fps, root_translation=root_translation, rotations=local,
                  name=name or action.name, offsets=offsets, metadata=metadata)


# --- any armature: the user's rig ---------------------------------------------------------------

def _topological(bones, chosen: list[str], stand_ins: dict) -> tuple[list[str], list[int]]:
    """``chosen`` bones parents first, each with the index of its nearest chosen ancestor
    (an ancestor in ``stand_ins`` counting as the chosen bone it stands for, unless that is itself).

    Bones whose chain does not reach the largest chosen tree (a rig's other roots: widgets,
    props, face helpers parented elsewhere) are left out, so the result has one root.
    """
    chosen_set = set(chosen)

    def chosen_parent(name: str) -> str | None:
        parent = bones[name].parent
        while parent is not None:
            found = stand_ins.get(parent.name, parent.name if parent.name in chosen_set else None)
            if found is not None and found != name:
                return found
            parent = parent.parent
        return None

    parent_of = {name: chosen_parent(name) for name in chosen}
    children: dict[str | None, list[str]] = {}
    for name in chosen:
        children.setdefault(parent_of[name], []).append(name)

    def tree(root: str) -> list[str]:
        order, stack = [], [root]
        while stack:
            name = stack.pop()
            order.append(name)
            stack.extend(reversed(children.get(name, [])))
        return order

    trees = [tree(root) for root in children.get(None, [])]
    if not trees:
        raise ValueError("the armature has no bones")
    order = max(trees, key=len)
    index = {name: j for j, name in enumerate(order)}
    return order, [index[parent_of[name]] if j else -1 for j, name in enumerate(order)]


def rig_skeleton(obj, joints=None, stand_ins=None) -> Skeleton:
    """The Skeleton of any armature object, for :func:`~motion_tensor.retarget.retarget`.

    Joints are bones (all of them, or ``joints``: ``{joint name: bone}``, the bone
    giving the joint's place in the tree and its rest head), parents first, each
    joint's parent its nearest chosen ancestor bone, or an ancestor that ``stand_ins``
    (``{bone: chosen bone}``) says stands for one (a generated Rigify rig's ORG bones and
    B-bone segments, whose mechanism bones sit between the body's bones).  The rest pose
    is the bones' heads in armature space (Blender's Z-up axes, metres) with identity
    rotations, as the core's rest poses are; a leaf's end site is its bone's tail.
    """
    if obj is None or obj.type != 'ARMATURE':
        raise ValueError(f"{getattr(obj, 'name', obj)!r} is not an armature object")
    bones = obj.data.bones
    joints = {b.name: b.name for b in bones} if joints is None else dict(joints)
    missing = sorted(bone for bone in joints.values() if bones.get(bone) is None)
    if missing:
        raise ValueError(f"armature {obj.name!r} has no bones {', '.join(missing)}")
    joint_of = {bone: joint for joint, bone in joints.items()}
    order, parents = _topological(bones, list(joints.values()), dict(stand_ins or {}))
    heads = np.array([bones[b].head_local for b in order], dtype=float).reshape(-1, 3)
    tails = np.array([bones[b].tail_local for b in order], dtype=float).reshape(-1, 3)
    parents = np.array(parents, dtype=np.int64)
    offsets = heads.copy()
    offsets[1:] -= heads[parents[1:]]
    has_children = np.zeros(len(order), dtype=bool)
    has_children[parents[1:]] = True
    rotations = ("Xrotation", "Yrotation", "Zrotation")
    channels = [("Xposition", "Yposition", "Zposition") + rotations] + [rotations] * (len(order) - 1)
    return Skeleton([joint_of[b] for b in order], parents, offsets, channels,
                    {j: tails[j] - heads[j] for j in np.flatnonzero(~has_children)}, up_axis="z",
                    metadata={"source": obj.name, "format": "blender armature"})


def _rig_rest(obj, bone_names: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """Rest rotations (as quaternions, (J, 4)) and heads ((J, 3)) of bones, armature space."""
    bones = obj.data.bones
    flat = np.empty(len(bones) * 16, dtype=np.float32)
    bones.foreach_get("matrix_local", flat)
    # foreach_get flattens matrices column by column
    index = {name: i for i, name in enumerate(bones.keys())}
    matrices = flat.reshape(-1, 4, 4).transpose(0, 2, 1).astype(float)[[index[n] for n in bone_names]]
    return matrix_to_quat(matrices[:, :3, :3]), matrices[:, :3, 3]


_EULER_ORDERS = ("XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX")


def _rotation_curves(mode: str, basis: np.ndarray) -> tuple[str, np.ndarray]:
    """``(property, values (F, n))`` of basis quaternions ``(F, 4)`` in a pose bone's rotation mode."""
    if mode in _EULER_ORDERS:  # Blender's 'XYZ' turns about X first: scipy's extrinsic "xyz"
        angles = np.empty((len(basis), 3))
        # the angles come in the order's sequence; rotation_euler holds them by axis
        angles[:, ["XYZ".index(axis) for axis in mode]] = quat_to_euler(basis, mode.lower())
        return "rotation_euler", np.unwrap(angles, axis=0)
    if mode == 'AXIS_ANGLE':
        sine = np.linalg.norm(basis[:, 1:], axis=1)
        angle = 2.0 * np.arctan2(sine, basis[:, 0])
        axis = np.where(sine[:, None] > 1e-12, basis[:, 1:] / np.maximum(sine, 1e-300)[:, None],
                        [0.0, 1.0, 0.0])
        return "rotation_axis_angle", np.column_stack([angle, axis])
    return "rotation_quaternion", basis


def write_rig_action(obj, motion: Motion, controls=None, action=None, name: str | None = None,
                     extra_curves=()):
    """Key a motion of :func:`rig_skeleton` ``(obj, ...)`` on the rig's pose bones and assign the Action.

    Parameters
    ----------
    obj : bpy.types.Object
        Any armature: its bones keep their rest orientations, rolls and rotation modes.
    motion : Motion
        On the rig's skeleton (rest rotations identity, armature space).
    controls : dict of str to str, optional
        ``{joint: pose bone keyed for it}`` (default the bone named like the joint);
        joints not in it are not keyed.  The root joint's bone also gets its location.
    action, name
        As in :func:`write_action`; an Action of the same layout is rewritten in place.
    extra_curves : sequence of (data_path, index, group, value)
        Constant curves keyed alongside (e.g. a rig's IK/FK switch).

    A pose bone composes as ``M_c = M_parent B_parent^-1 B_c Basis_c``.  With the
    chain between the bone and its joint's parent joint at rest, ``M_parent
    B_parent^-1`` turns by the parent joint's world rotation, so asking the bone
    to turn from its rest ``R_c`` with its joint, ``rot(M_c) = W_j R_c``, gives
    ``Basis_c = R_c^T L_j R_c`` (``L_j`` the joint's local rotation): one rest
    quaternion per bone, broadcast over the frames.  The root's location is
    ``R_c^T (p_0 - h_0)`` (``p_0`` the root joint's position, ``h_0`` its rest head).
    """
    skeleton = motion.skeleton
    controls = {n: n for n in skeleton.names} if controls is None else dict(controls)
    missing = sorted(b for b in controls.values() if obj.pose.bones.get(b) is None)
    if missing:
        raise ValueError(f"armature {obj.name!r} has no bones {', '.join(missing)}")
    joints = [j for j, n in enumerate(skeleton.names) if n in controls]
    bone_names = [controls[skeleton.names[j]] for j in joints]
    rest, heads = _rig_rest(obj, bone_names)
    local = motion.rotations[:, joints]
    basis = quat_multiply(quat_multiply(quat_conjugate(rest), local), rest)
    rotations = dict(zip(bone_names, np.swapaxes(basis, 0, 1)))
    locations = {}
    if joints and joints[0] == 0:
        locations[bone_names[0]] = (motion.root_translation - skeleton.offsets[0]) @ quat_to_matrix(rest[0])
    return write_pose_action(obj, rotations, locations, motion.fps, action, name or motion.name or "motion",
                             extra_curves)


def write_pose_action(obj, rotations: dict, locations: dict, fps: float, action=None, name: str = "motion",
                      extra_curves=()):
    """Key pose bones' basis rotations ``{bone: (F, 4) quaternions}`` (each in its bone's rotation
    mode, made continuous) and locations ``{bone: (F, 3)}``, plus constant ``extra_curves``
    (as in :func:`write_rig_action`), on ``action`` (new when None) and assign it."""
    layout, values = [], []
    n_frames = len(next(iter(rotations.values()))) if rotations else 0
    bones = list(rotations)
    stacked = make_continuous(np.stack([np.asarray(rotations[b], dtype=float) for b in bones], axis=1)
                              if bones else np.empty((0, 0, 4)), axis=0)
    stacked *= np.where(stacked[:1, :, :1] < 0, -1.0, 1.0)
    for bone, basis in zip(bones, np.swapaxes(stacked, 0, 1)):
        if bone in locations:
            layout += [(_bone_path(bone, "location"), i, bone) for i in range(3)]
            values += list(np.asarray(locations[bone]).T)
        prop, curves = _rotation_curves(obj.pose.bones[bone].rotation_mode, basis)
        layout += [(_bone_path(bone, prop), i, bone) for i in range(curves.shape[1])]
        values += list(curves.T)
    for path, index, group, value in extra_curves:
        layout.append((path, index, group))
        values.append(np.full(n_frames, float(value)))
    action = _write_curves(obj, action, name, layout, values, n_frames)
    action[FPS_PROPERTY] = fps
    return action


def y_up_skeleton(skeleton: Skeleton) -> Skeleton:
    """A Z-up skeleton (e.g. :func:`rig_skeleton`'s) expressed in Y-up axes, as BVH files have them:
    the inverse of :func:`axis_matrix`'s mapping, ``(x, y, z) -> (x, z, -y)``."""
    back = _Y_UP_TO_Z_UP  # row vectors: v @ A is A^T v
    return Skeleton(skeleton.names, skeleton.parents, skeleton.offsets @ back, skeleton.channels,
                    {j: v @ back for j, v in skeleton.end_sites.items()}, up_axis="y",
                    metadata=dict(skeleton.metadata))


def rig_motion_from_action(obj, skeleton: Skeleton, controls=None, action=None, name: str | None = None) -> Motion:
    """The Motion an Action poses on any armature, on its :func:`rig_skeleton`: the inverse of
    :func:`write_rig_action` (``L_j = R_c Basis_c R_c^T``; joints without curves keep the rest)."""
    controls = {n: n for n in skeleton.names} if controls is None else dict(controls)
    action, curves, frames = _action_curves(obj, action)
    joints = [j for j, n in enumerate(skeleton.names) if n in controls]
    bone_names = [controls[skeleton.names[j]] for j in joints]
    rest, _ = _rig_rest(obj, bone_names)
    local = np.tile([1.0, 0.0, 0.0, 0.0], (len(frames), skeleton.n_joints, 1))
    root_translation = np.repeat(skeleton.offsets[:1], len(frames), axis=0)
    for k, (j, bone) in enumerate(zip(joints, bone_names)):
        mode = obj.pose.bones[bone].rotation_mode
        if mode in _EULER_ORDERS:
            angles = _sampled(curves, frames, _bone_path(bone, "rotation_euler"), 3, [0.0, 0.0, 0.0])
            basis = None if angles is None else euler_to_quat(angles[:, ["XYZ".index(a) for a in mode]],
                                                              mode.lower())
        elif mode == 'AXIS_ANGLE':
            values = _sampled(curves, frames, _bone_path(bone, "rotation_axis_angle"), 4, [0.0, 0.0, 1.0, 0.0])
            basis = None if values is None else np.column_stack([
                np.cos(values[:, 0] / 2), np.sin(values[:, 0] / 2)[:, None] * values[:, 1:]
                / np.maximum(np.linalg.norm(values[:, 1:], axis=1, keepdims=True), 1e-300)])
        else:
            basis = _sampled(curves, frames, _bone_path(bone, "rotation_quaternion"), 4, [1.0, 0.0, 0.0, 0.0])
        if basis is not None:
            local[:, j] = quat_multiply(quat_multiply(rest[k], quat_normalize(basis)), quat_conjugate(rest[k]))
        if j == 0:
            location = _sampled(curves, frames, _bone_path(bone, "location"), 3, [0.0, 0.0, 0.0])
            if location is not None:
                root_translation = skeleton.offsets[0] + location @ quat_to_matrix(rest[k]).T
    fps = float(action.get(FPS_PROPERTY, 0.0)) or scene_rate(bpy.context.scene)
    return Motion(skeleton, fps=fps, root_translation=root_translation, rotations=local,
                  name=name or action.name)
