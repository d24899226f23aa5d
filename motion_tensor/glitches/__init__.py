"""Capture glitches: a joint that turns faster than a body can, and back (issue 21 §2).

Optical capture solvers sometimes put a joint on the wrong branch for a few
frames: HDM05's ``HDM_bk_depositFloorR_007`` turns ``rfemur`` 180° about the
thigh at frame 138 and back at 206 while ``rtibia`` bends the knee the other
way (a 54° step), so the knee stays where it is but the foot turns round; a
hand flips over for six frames; a shoulder hands its twist to the forearm in
three frames.  No body turns a joint by more than 45° in one 1/120 s capture
frame (:data:`MAX_TURN_RATE`), so such a step, alone or spread over up to
:data:`MAX_SPREAD` frames, is a glitch; :func:`find_glitches` names them and
:func:`repair_glitches` takes them out.

A joint that twists fast about its bone while a joint below it twists back,
the limb still (the twist moved from one bone to the other: a solver's or a
gap-fill's doing, :mod:`.handover`), is reported as a ``"twist handover"``
and spread over the frames around it.

A glitch runs from its first wrong frame (``start``) to the first right one
after it (``stop``, exclusive, as a slice): from a step to the step that
undoes it, or, when none does, to the nearer end of the clip.  A joint that
only steps because an ancestor's glitch moved it (the knee under the flipped
thigh) is that glitch's consequence, not a glitch of its own.

Repair (per glitch, the parents' first): the joint's rotation over the
glitch is corrected by the offset that the steps in and out show,
interpolated between the two (slerp) and motion-compensated by the step next
to each; when the offset turns the joint about its bone (the ``about_bone``
of a :class:`Glitch`) only that turn is taken out, so the bone stays exactly
where it was.  Each child then gets, of (a) its rotation composed with the
correction (it keeps its world orientation), (b) that with the turn handed on
about its own bone (it keeps its bone, and its children get the same choice)
and (c) its own rotation unchanged (it follows the corrected parent), the
first that leaves it without a step over the limit: (a) and (b) keep every
point of the limb where it was.  Frames outside the glitches are
not touched.

Examples
--------
>>> import numpy as np
>>> from motion_tensor.skeleton import Motion, Skeleton
>>> skel = Skeleton(names=["root", "arm", "hand"], parents=[-1, 0, 1],
...                 offsets=[[0, 0, 0], [0, 0, 0], [0.3, 0, 0]], end_sites={2: [0.1, 0, 0]})
>>> q = np.tile([1.0, 0.0, 0.0, 0.0], (40, 3, 1))
>>> q[10:15, 1] = [0.0, 1.0, 0.0, 0.0]          # the arm turned half round about itself
>>> clip = Motion(skel, fps=120, root_translation=np.zeros((40, 3)), rotations=q, name="take")
>>> [g.describe() for g in find_glitches(clip)]
['arm flip, frames 10–15']
>>> find_glitches(repair_glitches(clip))
[]
"""


from ..skeleton import Motion
from .detect import MAX_TURN_RATE, Glitch, _continuous, _spans, _steps, bone_axes, step_limit
from .handover import HANDOVER_KIND, find_handovers
from .repair import repair_glitches

__all__ = ["Glitch", "find_glitches", "repair_glitches", "repair_report", "step_limit", "bone_axes",
           "MAX_TURN_RATE", "HANDOVER_KIND"]


def find_glitches(motion: Motion) -> list[Glitch]:
    """The capture glitches of a clip, in time order (see the module docstring): flips and jumps,
    and twist handovers (kind ``"twist handover"``, :mod:`.handover`).

    Parameters
    ----------
    motion : Motion
        At its capture rate: the limit is :data:`MAX_TURN_RATE` degrees per
        second, so at 120 Hz a step of more than 45° (alone, or the mean of a
        flip spread over up to 4 frames).

    Returns
    -------
    list of Glitch
    """
    skeleton = motion.skeleton
    q = _continuous(motion)
    spans = _spans(q, skeleton, motion.fps, lambda: bone_axes(skeleton))
    handovers = find_handovers(q, skeleton, motion.fps, _steps(q), step_limit(motion.fps), spans) \
        if len(q) > 1 else []
    records = [s.record(skeleton) for s in spans] + [h.record(skeleton) for h in handovers]
    return sorted(records, key=lambda g: (g.start, g.joint))


def repair_report(motions) -> list[str]:
    """What :func:`repair_glitches` did to each of ``motions``, one line per clip that had glitches.

    ``"HDM_bk_depositFloorR_007_120: rfemur flip, frames 138–206, repaired"``, read from each
    clip's ``metadata["glitches_repaired"]`` (and ``["glitches_left"]``: ``"..., not repaired"``),
    as :func:`motion_tensor.load_many` with ``repair_glitches=True`` and ``build_tensor`` leave them.
    """
    lines = []
    for motion in motions:
        for key, outcome in (("glitches_repaired", "repaired"), ("glitches_left", "not repaired")):
            glitches = [Glitch(**g) for g in motion.metadata.get(key, ())]
            if glitches:
                lines.append(f"{motion.name}: " + "; ".join(g.describe() for g in glitches) + f", {outcome}")
    return lines
