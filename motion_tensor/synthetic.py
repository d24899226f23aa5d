"""A procedural, labelled clip set: HDM05-like skeletons performing simple styles.

Nothing here is recorded data.  Every skeleton and motion made by this
module says so in its ``metadata`` (``{"synthetic": True, ...}``), and clip
names start with ``SYN_``.  The set exists for tests with known ground truth
(the same code generates every cell, so truth and variation are controlled)
and for ``make demo`` on a machine without the mocap files.

The skeleton copies the HDM05 / CMU ASF layout: 31 joints (``root`` plus the
ASF bone names), 62 DOFs, the two hip joints without DOFs (so the quaternion
representation has 4 * 29 + 3 = 119 DOFs), ASF conventions (joint at the
bone's start, ``axis`` frames C, fixed-axis rotations in dof order).

Actors differ in bone-length scale, speed and movement amplitude; styles are
smooth DOF trajectories over a movement phase; repetitions add small, smooth
per-take variations.

Examples
--------
>>> motions = synthetic_motions(n_actors=3, n_styles=2, n_repetitions=2)
>>> len(motions), motions[0].skeleton.n_joints, motions[0].labels
(12, 31, {'actor': 'A1', 'style': 'grab', 'repetition': 1})
>>> motions[0].metadata["synthetic"]
True
"""

from __future__ import annotations

import numpy as np

from .errors import MotionTensorError
from .rotations import euler_to_quat
from .skeleton import Motion, Skeleton
from .tensor.representation import Representation

__all__ = ["hdm05_like_skeleton", "synthetic_motions", "STYLES"]

# (name, parent, direction, length in metres, dofs, axis in degrees (XYZ order))
_BONES = [
    ("lhipjoint", "root", (0.55, -0.8, 0.2), 0.10, "", (0, 0, 0)),
    ("lfemur", "lhipjoint", (0.34, -0.94, 0.0), 0.42, "xyz", (0, 0, 20)),
    ("ltibia", "lfemur", (0.34, -0.94, 0.0), 0.42, "x", (0, 0, 20)),
    ("lfoot", "ltibia", (0.0, -0.3, 0.95), 0.14, "xz", (-90, 7, 20)),
    ("ltoes", "lfoot", (0.0, 0.0, 1.0), 0.06, "x", (-90, 7, 20)),
    ("rhipjoint", "root", (-0.55, -0.8, 0.2), 0.10, "", (0, 0, 0)),
    ("rfemur", "rhipjoint", (-0.34, -0.94, 0.0), 0.42, "xyz", (0, 0, -20)),
    ("rtibia", "rfemur", (-0.34, -0.94, 0.0), 0.42, "x", (0, 0, -20)),
    ("rfoot", "rtibia", (0.0, -0.3, 0.95), 0.14, "xz", (-90, -7, -20)),
    ("rtoes", "rfoot", (0.0, 0.0, 1.0), 0.06, "x", (-90, -7, -20)),
    ("lowerback", "root", (0.0, 1.0, -0.05), 0.12, "xyz", (0, 0, 0)),
    ("upperback", "lowerback", (0.0, 1.0, 0.0), 0.12, "xyz", (0, 0, 0)),
    ("thorax", "upperback", (0.0, 1.0, 0.0), 0.12, "xyz", (0, 0, 0)),
    ("lowerneck", "thorax", (0.0, 1.0, 0.05), 0.09, "xyz", (0, 0, 0)),
    ("upperneck", "lowerneck", (0.0, 1.0, 0.0), 0.09, "xyz", (0, 0, 0)),
    ("head", "upperneck", (0.0, 1.0, 0.0), 0.09, "xyz", (0, 0, 0)),
    ("lclavicle", "thorax", (0.95, 0.3, 0.0), 0.17, "yz", (0, 0, 0)),
    ("lhumerus", "lclavicle", (1.0, 0.0, 0.0), 0.28, "xyz", (0, 0, 90)),
    ("lradius", "lhumerus", (1.0, 0.0, 0.0), 0.25, "x", (0, 0, 90)),
    ("lwrist", "lradius", (1.0, 0.0, 0.0), 0.02, "y", (0, 0, 90)),
    ("lhand", "lwrist", (1.0, 0.0, 0.0), 0.08, "xz", (0, 0, 90)),
    ("lfingers", "lhand", (1.0, 0.0, 0.0), 0.06, "x", (0, 0, 90)),
    ("lthumb", "lwrist", (0.7, 0.0, 0.7), 0.05, "xz", (-90, 45, 0)),
    ("rclavicle", "thorax", (-0.95, 0.3, 0.0), 0.17, "yz", (0, 0, 0)),
    ("rhumerus", "rclavicle", (-1.0, 0.0, 0.0), 0.28, "xyz", (0, 0, -90)),
    ("rradius", "rhumerus", (-1.0, 0.0, 0.0), 0.25, "x", (0, 0, -90)),
    ("rwrist", "rradius", (-1.0, 0.0, 0.0), 0.02, "y", (0, 0, -90)),
    ("rhand", "rwrist", (-1.0, 0.0, 0.0), 0.08, "xz", (0, 0, -90)),
    ("rfingers", "rhand", (-1.0, 0.0, 0.0), 0.06, "x", (0, 0, -90)),
    ("rthumb", "rwrist", (-0.7, 0.0, 0.7), 0.05, "xz", (-90, -45, 0)),
]

_STANDING_ROOT_HEIGHT = 0.93  # metres above the floor for scale 1 (femur + tibia + foot drop)

# Style -> {(joint, axis): (amplitude in degrees, profile)}; profiles over the phase s in [0, 1]:
# "bump" goes there and back (sin^2(pi s)), "cycle" is one full oscillation (sin 2 pi s).
STYLES = {
    "grab": {("rhumerus", "z"): (-110, "bump"), ("rhumerus", "x"): (-30, "bump"),
             ("rradius", "x"): (40, "bump"), ("rclavicle", "z"): (-15, "bump"),
             ("thorax", "z"): (8, "bump"), ("head", "x"): (-20, "bump"), ("root", "y"): (0.06, "bump")},
    "deposit": {("lowerback", "x"): (35, "bump"), ("upperback", "x"): (20, "bump"),
                ("lfemur", "x"): (-60, "bump"), ("rfemur", "x"): (-60, "bump"),
                ("ltibia", "x"): (90, "bump"), ("rtibia", "x"): (90, "bump"),
                ("rhumerus", "x"): (-50, "bump"), ("rradius", "x"): (30, "bump"),
                ("root", "y"): (-0.35, "bump")},
    "squat": {("lfemur", "x"): (-95, "bump"), ("rfemur", "x"): (-95, "bump"),
              ("ltibia", "x"): (120, "bump"), ("rtibia", "x"): (120, "bump"),
              ("lfoot", "x"): (-25, "bump"), ("rfoot", "x"): (-25, "bump"),
              ("lhumerus", "x"): (-70, "bump"), ("rhumerus", "x"): (-70, "bump"),
              ("lowerback", "x"): (20, "bump"), ("root", "y"): (-0.45, "bump")},
    "wave": {("rhumerus", "z"): (-140, "bump"), ("rradius", "x"): (60, "cycle"),
             ("rhand", "z"): (30, "cycle"), ("head", "y"): (15, "cycle"), ("thorax", "y"): (10, "cycle")},
}


def hdm05_like_skeleton(scale: float = 1.0, name: str = "synthetic") -> Skeleton:
    """The 31-joint HDM05-like skeleton, bone lengths multiplied by ``scale``.

    Joint names, hierarchy and DOFs follow the HDM05 ASF files; lengths and
    axis frames are round, plausible values, not any actor's.  Y is up, left
    is +x, the subject faces +z.
    """
    names = ["root"] + [b[0] for b in _BONES]
    parents, offsets, channels, axes = [-1], [np.zeros(3)], [
        ("Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation")], [(0, 0, 0)]
    tip = {"root": np.zeros(3)}
    for bone, parent, direction, length, dofs, axis in _BONES:
        parents.append(names.index(parent))
        offsets.append(tip[parent])  # ASF: a joint sits at its parent bone's end
        direction = np.asarray(direction, float)
        tip[bone] = direction / np.linalg.norm(direction) * length * scale
        channels.append(tuple(f"{d.upper()}rotation" for d in dofs))
        axes.append(axis)
    children = {p for p in parents if p >= 0}
    end_sites = {j: tip[names[j]] for j in range(1, len(names)) if j not in children}
    axis_rotations = euler_to_quat(np.asarray(axes, float), "xyz", degrees=True)
    return Skeleton(names=names, parents=parents, offsets=offsets, channels=channels,
                    end_sites=end_sites, up_axis="y", axis_rotations=axis_rotations,
                    metadata={"format": "asf", "synthetic": True, "scale": scale,
                              "generator": "motion_tensor.synthetic", "name": name})


def _dof_columns(skeleton: Skeleton) -> dict[tuple[str, str], int]:
    """Column of each (joint, axis) rotation DOF in the Euler DOF layout (3 translations first)."""
    columns, k = {}, 3
    for j in skeleton.rotating_joints():
        for channel in skeleton.rotation_channels(int(j)):
            columns[(skeleton.names[j], channel[0].lower())] = k
            k += 1
    return columns


def _profile(kind: str, phase: np.ndarray) -> np.ndarray:
    return np.sin(np.pi * phase) ** 2 if kind == "bump" else np.sin(2 * np.pi * phase)


def synthetic_motions(n_actors: int = 5, n_styles: int = 2, n_repetitions: int = 3,
                      n_frames: int = 60, fps: float = 30.0, vary_timing: bool = False,
                      variation: float = 0.03, seed: int = 0) -> list[Motion]:
    """A labelled grid of synthetic clips: every actor performs every style several times.

    Parameters
    ----------
    n_actors : int
        Actors ``"A1"``, ``"A2"``, ...; each has its own bone-length scale
        (0.9-1.1), movement amplitude (0.85-1.15) and speed.
    n_styles : int
        The first ``n_styles`` of :data:`STYLES` (``grab``, ``deposit``,
        ``squat``, ``wave``).
    n_repetitions : int
        Takes ``1 .. n_repetitions`` per actor and style, differing by small
        smooth variations of amplitude, timing and pose.
    n_frames : int
        Frames of a clip at speed 1.
    fps : float
    vary_timing : bool
        False: every clip has ``n_frames`` frames and actors differ in timing
        only inside it (a non-linear phase), so the set is already aligned
        up to that.  True: an actor's speed also changes the clip length, as
        in real recordings, for exercising the time warping.
    variation : float
        Relative size of the per-repetition variations.
    seed : int
        Everything is reproducible from it.

    Returns
    -------
    list of Motion
        Labels ``actor``, ``style``, ``repetition`` (int); metadata marks
        them synthetic.
    """
    styles = list(STYLES)[:n_styles]
    if not (1 <= n_styles <= len(STYLES) and n_actors >= 1 and n_repetitions >= 1 and n_frames >= 2):
        raise MotionTensorError(f"synthetic_motions needs 1..{len(STYLES)} styles and positive counts, got "
                         f"{n_actors} actors, {n_styles} styles, {n_repetitions} repetitions, {n_frames} frames")
    rng = np.random.default_rng(seed)
    motions = []
    for a in range(n_actors):
        scale = 1.0 + 0.2 * (rng.random() - 0.5)
        amplitude = 1.0 + 0.3 * (rng.random() - 0.5)
        speed = 1.0 + 0.4 * (rng.random() - 0.5)
        posture = rng.normal(0.0, 4.0, 62)  # degrees: each actor's own idle pose
        posture[:3] = 0.0
        skeleton = hdm05_like_skeleton(scale, name=f"A{a + 1}")
        columns = _dof_columns(skeleton)
        codec = Representation(skeleton, "euler")
        for style in styles:
            for rep in range(1, n_repetitions + 1):
                frames = max(2, round(n_frames / speed)) if vary_timing else n_frames
                u = np.linspace(0.0, 1.0, frames)
                gamma = speed * (1.0 + variation * rng.normal())
                phase = u ** gamma  # faster actors reach the pose earlier
                dofs = np.tile(np.radians(posture + rng.normal(0.0, 20 * variation, 62)), (frames, 1))
                dofs[:, :3] = 0.0
                take_gain = amplitude * (1.0 + variation * rng.normal())
                wobble = variation * np.sin(2 * np.pi * (u * rng.uniform(1, 2) + rng.random()))
                for (joint, axis), (amp, kind) in STYLES[style].items():
                    curve = take_gain * amp * _profile(kind, phase) * (1.0 + wobble)
                    if joint == "root":
                        dofs[:, "xyz".index(axis)] += curve * scale
                    else:
                        dofs[:, columns[(joint, axis)]] += np.radians(curve)
                dofs[:, 1] += _STANDING_ROOT_HEIGHT * scale
                rotations, root = codec.decode(dofs)
                motions.append(Motion(
                    skeleton, fps=fps, root_translation=root, rotations=rotations,
                    name=f"SYN_A{a + 1}_{style}_{rep}",
                    labels={"actor": f"A{a + 1}", "style": style, "repetition": rep},
                    metadata={"synthetic": True, "generator": "motion_tensor.synthetic", "seed": seed,
                              "scale": scale, "amplitude": amplitude, "speed": speed}))
    return motions
