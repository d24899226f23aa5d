"""Root motion for game engines: the root's travel kept, removed, or moved onto the object.

:func:`root_motion` splits a clip's world pose into a per-frame *object*
transform (what an armature object or a game engine's character controller
carries) and the motion relative to it, ``world = object ∘ motion``:

``'KEEP'``
    The clip as it is; the object stays at the origin (identity).
``'IN_PLACE'``
    The root's horizontal travel is removed, its vertical motion and heading
    are kept: a loop that walks on the spot, for an engine that moves the
    character itself.  The object stays at the origin, the travel is gone.
``'OBJECT'``
    The horizontal travel and the heading move onto the object: it slides
    along the floor plane and turns about the up axis, and the root bone
    stays over it.  Composing the object transform with the motion gives the
    clip's world pose back exactly (up to rounding).

The travel is the root's path on the floor plane, smoothed over
:data:`SMOOTHING_SECONDS` (a Gaussian of that standard deviation, about
one stride of a walk): the object glides instead of swaying with every step,
and the sway, bob and surge of the pelvis stay in the motion, as an animator
expects from an in-place loop.  The clip's ends are continued by point
reflection before filtering, so a steady walk's travel is kept to its
first and last frame instead of lagging there.  The heading is the body's
facing (:func:`~motion_tensor.physics.facing.facing_directions`, from the
hips), unwrapped and smoothed alike so that the object turns smoothly
instead of following the pelvis' swing, measured from the skeleton's
rest-pose forward (:func:`~motion_tensor.physics.facing.rest_forward`): in
the object's frame the body faces the way the rig faces in its rest pose.
Up and floor plane are the skeleton's (``Skeleton.up_axis``, the file's up
axis; vertical components are never changed).

Examples
--------
>>> import numpy as np
>>> from motion_tensor.skeleton import Motion
>>> from motion_tensor.synthetic import hdm05_like_skeleton
>>> skel = hdm05_like_skeleton()                              # y up, facing +z
>>> frames = np.arange(61)
>>> walk = Motion(skel, 30, np.stack([0 * frames, 1 + 0 * frames, 0.05 * frames], 1),
...               np.tile([1.0, 0, 0, 0], (61, skel.n_joints, 1)))
>>> split = root_motion(walk, "OBJECT")
>>> np.round(split.object_translation[-1], 9) + 0.0          # the object walked the 3 m
array([0., 0., 3.])
>>> bool(np.allclose(split.in_world().positions(), walk.positions(), atol=1e-12))
True
>>> np.round(root_motion(walk, "IN_PLACE").motion.root_translation[-1], 9) + 0.0
array([0., 1., 0.])
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import gaussian_filter1d

from .errors import MotionTensorError
from .physics.facing import facing_directions, heading_angle, rest_forward, up_rotation
from .rotations import IDENTITY, quat_apply, quat_conjugate, quat_multiply
from .skeleton import Motion

__all__ = ["RootMotion", "root_motion", "check_root_motion_mode", "ROOT_MOTION_MODES", "SMOOTHING_SECONDS"]

#: The modes :func:`root_motion` takes.
ROOT_MOTION_MODES = ("KEEP", "IN_PLACE", "OBJECT")
#: Standard deviation (seconds) of the Gaussian that smooths the travel and the heading:
#: a walk's stride lasts about a second, its side-to-side sway then is 2 % of its amplitude.
SMOOTHING_SECONDS = 0.5

_UP = {"y": 1, "z": 2}


@dataclass(frozen=True, eq=False)
class RootMotion:
    """A clip split into an object transform per frame and the motion relative to it.

    Attributes
    ----------
    motion : Motion
        The motion in the object's frame.
    object_translation : ndarray, shape (F, 3)
        The object's position per frame, metres, in the motion's world axes;
        on the floor plane (its up component is 0).
    object_rotation : ndarray, shape (F, 4)
        The object's orientation per frame, w-first quaternions, rotations
        about the up axis.
    mode : str
        The :data:`ROOT_MOTION_MODES` entry that made it.
    """

    motion: Motion
    object_translation: np.ndarray
    object_rotation: np.ndarray
    mode: str

    def in_world(self) -> Motion:
        """The motion with the object transform composed into its root: the world pose."""
        rotations = self.motion.rotations.copy()
        rotations[:, 0] = quat_multiply(self.object_rotation, rotations[:, 0])
        return self.motion.copy(
            root_translation=quat_apply(self.object_rotation, self.motion.root_translation)
            + self.object_translation, rotations=rotations)


def root_motion(motion: Motion, mode: str = "KEEP") -> RootMotion:
    """The clip with its root's travel kept, removed or moved onto the object (module notes).

    Parameters
    ----------
    motion : Motion
    mode : {"KEEP", "IN_PLACE", "OBJECT"}

    Returns
    -------
    RootMotion
        ``in_world()`` gives ``motion``'s world pose back for ``'KEEP'`` and
        ``'OBJECT'``; for ``'IN_PLACE'`` the object is the identity and the
        travel is gone.  ``motion.metadata["root_motion"]`` records the mode.

    Raises
    ------
    MotionTensorError
        ``mode`` is not one of :data:`ROOT_MOTION_MODES`.
    """
    check_root_motion_mode(mode, f"root motion of {motion.name!r}")
    n_frames = motion.n_frames
    metadata = {**motion.metadata, "root_motion": mode}
    identity = RootMotion(motion.copy(metadata=metadata), np.zeros((n_frames, 3)),
                          np.tile(IDENTITY, (n_frames, 1)), mode)
    if mode == "KEEP":
        return identity
    sigma = SMOOTHING_SECONDS * motion.fps
    travel = motion.root_translation.copy()
    travel[:, _UP[motion.skeleton.up_axis]] = 0.0
    travel = _smoothed(travel, sigma)
    if mode == "IN_PLACE":
        return RootMotion(identity.motion.copy(root_translation=motion.root_translation - travel),
                          identity.object_translation, identity.object_rotation, mode)
    up_axis = motion.skeleton.up_axis
    heading = np.array([heading_angle(d, up_axis) for d in facing_directions(motion)])
    heading = _smoothed(np.unwrap(heading)[:, None], sigma)[:, 0]
    turn = up_rotation(heading - heading_angle(rest_forward(motion), up_axis), up_axis)
    back = quat_conjugate(turn)
    rotations = motion.rotations.copy()
    rotations[:, 0] = quat_multiply(back, rotations[:, 0])
    return RootMotion(identity.motion.copy(
        root_translation=quat_apply(back, motion.root_translation - travel), rotations=rotations),
        travel, turn, mode)


def check_root_motion_mode(mode, where: str) -> None:
    """Refuse, saying ``where``, a mode that is not one of :data:`ROOT_MOTION_MODES`."""
    if mode not in ROOT_MOTION_MODES:
        raise MotionTensorError(f"{where}: the root motion must be one of "
                                f"{', '.join(map(repr, ROOT_MOTION_MODES))}, got {mode!r}")


def _smoothed(values: np.ndarray, sigma: float) -> np.ndarray:
    """``values (F, K)`` smoothed along time by a Gaussian of ``sigma`` frames, the ends continued
    by point reflection (``2 x_0 - x_k``), which keeps a straight line exactly."""
    n_frames = len(values)
    if n_frames < 2:
        return values.copy()
    pad = min(n_frames - 1, int(np.ceil(4 * sigma)))
    before = 2 * values[0] - values[pad:0:-1]
    after = 2 * values[-1] - values[-2:-pad - 2:-1]
    padded = np.concatenate([before, values, after])
    return gaussian_filter1d(padded, sigma, axis=0, mode="nearest", truncate=4.0)[pad:pad + n_frames]
