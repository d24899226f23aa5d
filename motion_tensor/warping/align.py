"""Warping motions onto a reference's time axis.

A warping path pairs frames of a motion (column 0) with frames of a reference
(column 1).  :func:`warp_to_reference` turns the motion into one frame per
reference frame, sampled along a smooth time map through the path
(:func:`time_map`), not frame by frame: a path drops, holds and merges whole
frames, which would show as stutter.  :func:`align_motions` computes the paths
for a set of clips on physics features with the multiscale DTW of :mod:`.dtw`
and warps them all.

Examples
--------
>>> import numpy as np
>>> from motion_tensor.skeleton import Motion, Skeleton
>>> skel = Skeleton(names=["root"], parents=[-1], offsets=[[0, 0, 0]])
>>> clip = Motion(skel, fps=30, root_translation=np.arange(4.0)[:, None] * [1, 0, 0],
...               rotations=np.tile([1.0, 0, 0, 0], (4, 1, 1)))
>>> path = np.array([[0, 0], [1, 1], [1, 2], [2, 3], [3, 3]])   # frame 1 held, 2 and 3 merged
>>> warped = warp_to_reference(clip, path, 4)
>>> warped.metadata["warping_times"].round(3)   # 0.1 s of smoothing irons out the hold and merge
array([0.   , 0.996, 1.996, 3.   ])
>>> warped.root_translation[:, 0].round(3)
array([0.   , 0.996, 1.996, 3.   ])
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Mapping, Sequence

import numpy as np
from scipy.interpolate import PchipInterpolator
from scipy.ndimage import gaussian_filter1d

from ..errors import MotionTensorError
from ..rates import same_rate
from ..rotations import (make_continuous, quat_conjugate, quat_exp, quat_log, quat_multiply,
                         quat_normalize)
from ..skeleton import Motion
from .dtw import multiscale_dtw_path

__all__ = ["warp_to_reference", "align_motions", "time_map", "TIME_MAP_SMOOTHING", "DURATION_RATIO",
           "REFERENCES", "duration_groups", "reference_groups", "group_references"]


def _check_path(path, n_motion: int, n_reference: int, name: str) -> np.ndarray:
    """``path`` as an int64 array, checked to run from ``(0, 0)`` to both ends in unit steps."""
    path = np.asarray(path)
    if path.ndim != 2 or path.shape[1] != 2 or path.dtype.kind not in "iu":
        raise MotionTensorError(f"warp_to_reference {name!r}: the path must be a (K, 2) integer "
                                f"array of (motion frame, reference frame), got {path.dtype} "
                                f"{path.shape}")
    steps = np.diff(path, axis=0)
    if (path[0].tolist() != [0, 0] or path[-1].tolist() != [n_motion - 1, n_reference - 1]
            or np.any(steps < 0) or np.any(steps > 1) or np.any(steps.sum(axis=1) == 0)):
        raise MotionTensorError(
            f"warp_to_reference {name!r}: the path must run from (0, 0) to ({n_motion - 1}, "
            f"{n_reference - 1}) in steps (1, 0), (0, 1), (1, 1) for a {n_motion}-frame motion "
            f"and {n_reference} reference frames")
    return path.astype(np.int64)


#: Standard deviation, in seconds, of the Gaussian that smooths a warping path's time map.  A
#: DTW path steps by whole frames, dropping, holding or merging them, which a clip sampled along
#: it shows as stutter (13x the jerk of the clips on the shared HDM05 models).  More smoothing
#: removes more of it but also of the warp itself, which a short clip's fast movements need:
#: at 0.05 s the warped cells of grab + deposit keep 3.5x the jerk of their clips, at 0.1 s 2.0x,
#: at 0.15 s 1.6x; a known warp of a hop (speed changes of period 0.27 s) is recovered within
#: 0.34, 0.87 and 1.47 deg of the clip (benchmarks/quality.py, tests/warping/test_align.py).
TIME_MAP_SMOOTHING = 0.1

#: The slowest a warped motion runs, as a share of its mean rate along the reference: a path
#: holding a source frame longer than the smoothing would stop the clip; just above zero, the time
#: map increases strictly while keeping the hold.
SLOWEST_RATE = 0.05


def _smooth(staircase: np.ndarray, fps: float) -> np.ndarray:
    """``staircase`` smoothed by a Gaussian of :data:`TIME_MAP_SMOOTHING` seconds, after an odd
    reflection about both ends (which keeps the ends and a straight line where they are)."""
    sigma = TIME_MAP_SMOOTHING * fps
    reach = int(np.ceil(4.0 * sigma))        # gaussian_filter1d's kernel reaches 4 sigma
    padded = np.pad(staircase, reach, mode="reflect", reflect_type="odd")
    return gaussian_filter1d(padded, sigma, mode="nearest")[reach:len(padded) - reach]


def time_map(path, n_motion: int, n_frames: int, fps: float) -> np.ndarray:
    """The source frame (fractional) shown at each reference frame, smooth and strictly increasing.

    Each reference frame first takes the mean of the motion frames the path pairs with it; the
    ends are the motion's first and last frames.  That staircase is smoothed by a Gaussian of
    :data:`TIME_MAP_SMOOTHING` seconds (``fps``: the reference's rate) after an odd reflection
    about both ends, which keeps the ends where they are and a straight map straight; then every
    step is raised to at least :data:`SLOWEST_RATE` of the mean step, the excess taken
    proportionally from the faster steps, so that the map rises strictly from the first frame to
    the last.

    Parameters
    ----------
    path : array_like of int, shape (K, 2)
        ``(motion frame, reference frame)`` pairs, as :func:`warp_to_reference` takes them.
    n_motion, n_frames : int
        Frames of the motion and of the reference.
    fps : float
        The reference's rate.

    Returns
    -------
    ndarray, shape (n_frames,)
    """
    path = _check_path(path, n_motion, n_frames, "")
    counts = np.bincount(path[:, 1], minlength=n_frames)
    staircase = np.bincount(path[:, 1], weights=path[:, 0], minlength=n_frames) / counts
    last = float(n_motion - 1)
    if n_frames == 1:
        return staircase
    staircase[[0, -1]] = 0.0, last
    smooth = _smooth(staircase, fps)
    if last == 0.0:
        return np.zeros(n_frames)
    slowest = SLOWEST_RATE * last / (n_frames - 1)
    excess = np.maximum(np.diff(smooth), slowest) - slowest
    steps = slowest + excess * ((last - slowest * (n_frames - 1)) / excess.sum())
    times = np.concatenate([[0.0], np.cumsum(steps)])
    times[-1] = last
    return times


def warp_to_reference(motion: Motion, path, n_frames: int, fps: float | None = None) -> Motion:
    """The motion on a reference's time axis, one frame per reference frame.

    The path gives a smooth, strictly increasing time map (:func:`time_map`),
    and the motion is sampled at its fractional frames, by slerp between
    neighbouring frames for rotations and linearly for root translation and
    offsets, as :func:`motion_tensor.preprocess.resample` does: so the warped
    motion is as smooth as the clip, however the path steps.

    Parameters
    ----------
    motion : Motion
    path : array_like of int, shape (K, 2)
        ``(motion frame, reference frame)`` pairs from ``(0, 0)`` to
        ``(motion.n_frames - 1, n_frames - 1)``, e.g. from
        ``dtw_path(motion_features, reference_features)``.
    n_frames : int
        Frames of the reference.
    fps : float, optional
        Rate of the result (the reference's); defaults to the motion's.  The
        time map's smoothing is in seconds at this rate.

    Returns
    -------
    Motion
        ``n_frames`` frames; ``metadata["warping_path"]`` keeps the path and
        ``metadata["warping_times"]`` the time map (the motion's frame shown at
        each frame).
    """
    path = _check_path(path, motion.n_frames, int(n_frames), motion.name)
    rate = motion.fps if fps is None else float(fps)
    return _sampled_along(motion, time_map(path, motion.n_frames, int(n_frames), rate), rate, path)


def _sampled_along(motion: Motion, times: np.ndarray, rate: float, path: np.ndarray, step: int = 1) -> Motion:
    """The motion at fractional frames ``times[::step]`` (slerp and lerp between neighbours), at
    ``rate / step``; ``metadata["warping_times"]`` keeps all of ``times``."""
    sampled = times[::step]
    last = motion.n_frames - 1
    k = np.minimum(np.floor(sampled).astype(np.int64), max(last - 1, 0))
    following = np.minimum(k + 1, last)
    fraction = sampled - k
    q = make_continuous(quat_normalize(motion.rotations), axis=0)
    # quat_slerp(q[k], q[following], fraction), with each pair's rotation between taken once: a clip
    # stretched onto a longer reference samples each pair of neighbouring frames several times
    pairs, pair_of = np.unique(k, return_inverse=True)
    between = quat_log(quat_multiply(quat_conjugate(q[pairs]), q[np.minimum(pairs + 1, last)]))
    rotations = quat_multiply(q[k], quat_exp(fraction[:, None, None] * between[pair_of]))

    def lerp(x):
        return x[k] + (x[following] - x[k]) * fraction.reshape((-1,) + (1,) * (x.ndim - 1))

    return motion.copy(
        fps=rate / step, rotations=rotations,
        root_translation=lerp(motion.root_translation),
        offsets=None if motion.offsets is None else lerp(motion.offsets),
        metadata={**motion.metadata, "warping_path": path, "warping_times": times})


def _is_spec(features) -> bool:
    """Whether ``features`` names physics features (a preset or a list of names)."""
    return isinstance(features, str) or (
        isinstance(features, (list, tuple)) and len(features) > 0
        and all(isinstance(f, str) for f in features))


def _physics():
    """:mod:`motion_tensor.physics.features`, which feature specs need."""
    try:
        from ..physics import features
    except ImportError as err:      # the physics module is optional for callers with features
        raise MotionTensorError(
            f"align_motions: feature specs need motion_tensor.physics, which could not be "
            f"imported ({err}); pass a callable or precomputed arrays") from err
    return features


def _feature_arrays(motions: Sequence[Motion], features) -> list[np.ndarray]:
    if callable(features):
        arrays = [np.asarray(features(m), dtype=float) for m in motions]
    elif _is_spec(features):
        arrays = [_physics().motion_features(m, features) for m in motions]
    else:
        arrays = [np.asarray(f, dtype=float) for f in features]
        if len(arrays) != len(motions):
            raise MotionTensorError(f"align_motions: {len(arrays)} feature arrays for "
                                    f"{len(motions)} motions")
    for motion, array in zip(motions, arrays):
        if array.ndim != 2 or len(array) != motion.n_frames:
            raise MotionTensorError(
                f"align_motions: features of {motion.name!r} must have shape ({motion.n_frames}, d), "
                f"got {array.shape}")
    return arrays


#: A block shorter than this fraction of its longest frame in the clip is rounding, not a
#: direction: the features are derivatives of positions, whose rounding leaves about 1e-13 of a
#: block's peak where a segment stands still (HDM_tr_grabHighR_025 holds still for a few frames).
#: The cosine cost normalises what is left, so that noise would weigh as much as a real movement
#: and turn with the clip's heading.  The square root of eps is far above the rounding and far
#: below any movement.
STILL_FRACTION = float(np.sqrt(np.finfo(float).eps))


def _blocks(features: np.ndarray, size: int, name: str, unit: bool) -> np.ndarray:
    """Each frame's consecutive ``size``-column blocks, zero where shorter than
    :data:`STILL_FRACTION` of the block's longest frame in the clip, and else
    scaled to unit length when ``unit``."""
    if features.shape[1] % size:
        raise MotionTensorError(f"align_motions: features of {name!r} have {features.shape[1]} "
                                f"columns, not a multiple of the group size {size} (group_size=None "
                                "compares the raw vectors)")
    blocks = features.reshape(len(features), -1, size)
    norm = np.linalg.norm(blocks, axis=2, keepdims=True)
    moving = (norm > STILL_FRACTION * norm.max(axis=0, initial=0.0)) & (norm > 0)
    if unit:
        blocks = np.divide(blocks, norm, out=np.zeros_like(blocks), where=moving)
    else:
        blocks = np.where(moving, blocks, 0.0)
    return blocks.reshape(features.shape)


#: Styles (or other groups of clips) whose typical durations differ by more than this factor are
#: different motion classes and are not warped onto each other (:func:`duration_groups`): a DTW path
#: between a jog and a hop pairs unrelated poses, and a hop's 22 frames at 30 Hz cannot hold four
#: jog steps (they glide at 2-5 m/s).  The median takes of the shared HDM05 classes (120 Hz):
#: grabHighR 2.10 s and depositFloorR 2.67 s (1.27x), one class of reaching motions that the paper
#: aligns on one reference, stay together; hopBothLegs1hops 0.78 s against jogLeftCircle4StepsRstart
#: 2.02 s (2.59x) or throwBasketball 3.01 s (3.86x), and squat1Reps 1.61 s against lieDownFloor
#: 5.59 s (3.47x), are split.  Single takes spread far more (grabHighR 1.42-3.83 s), so the medians
#: decide, not the takes; and a few takes' medians spread too (two actors' grabHighR and
#: depositFloorR takes: 2.08 and 3.17 s, 1.52x), so the factor sits between one class's spread and
#: different classes' (2.59x and more).
DURATION_RATIO = 2.0


def duration_groups(durations: Mapping[Hashable, Sequence[float]],
                    ratio: float = DURATION_RATIO) -> list[list]:
    """Labels whose median durations lie within ``ratio`` of each other, shortest first.

    Sorted by median duration, each group takes the next label while its median is at most
    ``ratio`` times the group's shortest (so no two labels in a group are further apart than
    ``ratio``); the next label starts a new group.

    >>> duration_groups({"hop": [0.7, 0.8], "jog": [2.0], "grab": [2.1], "deposit": [2.7]})
    [['hop'], ['jog', 'grab', 'deposit']]
    """
    if not ratio >= 1.0:
        raise MotionTensorError(f"duration_groups: ratio must be at least 1, got {ratio}")
    medians = {label: float(np.median(values)) for label, values in durations.items()}
    groups: list[list] = []
    shortest = 0.0
    for label in sorted(medians, key=lambda k: medians[k]):
        if groups and medians[label] <= ratio * shortest:
            groups[-1].append(label)
        else:
            groups.append([label])
            shortest = medians[label]
    return groups


def _duration(motion: Motion) -> float:
    return (motion.n_frames - 1) / motion.fps


#: What :func:`reference_groups` (and ``build_tensor(references=...)``) accept.
REFERENCES = ("auto", "one", "per_style")


def reference_groups(motions: Sequence[Motion], mode: str = "style", references: str = "auto",
                     ratio: float = DURATION_RATIO) -> "list[int] | None":
    """Per motion, the index of the group :func:`align_motions` warps onto a reference of its own,
    by the motion's ``labels[mode]``; None: one reference for all.

    ``"auto"``: the labels' :func:`duration_groups` (one group, hence None, when all medians lie
    within ``ratio``); ``"per_style"``: each label its own group (shortest median first);
    ``"one"``: None.  ``"auto"``
    without a ``mode`` label on every clip is None too.
    """
    if references not in REFERENCES:
        raise MotionTensorError(f"references must be one of {REFERENCES}, got {references!r}")
    unlabelled = [m.name or f"motion {k}" for k, m in enumerate(motions) if mode not in m.labels]
    if references == "one" or (references == "auto" and unlabelled):
        return None
    if unlabelled:
        raise MotionTensorError(f"references={references!r} groups clips by their {mode!r} label, which "
                                f"{', '.join(unlabelled)} lack")
    durations: dict = {}
    for motion in motions:
        durations.setdefault(motion.labels[mode], []).append(_duration(motion))
    grouped = duration_groups(durations, ratio) if references == "auto" else \
        [[label] for label in sorted(durations, key=lambda k: np.median(durations[k]))]
    if len(grouped) == 1:
        return None
    group_of = {label: k for k, group in enumerate(grouped) for label in group}
    return [group_of[m.labels[mode]] for m in motions]


def group_references(motions: Sequence[Motion], groups: Sequence[Hashable],
                     reference: "int | Mapping" = 0) -> dict:
    """Each group's reference: ``{group: index into motions}``.

    ``reference`` (an index) is its own group's; a mapping gives some groups theirs.  Any other
    group takes its clip nearest the group's median duration (in ratio; the first of equals), the
    take most typical of its class.
    """
    motions, groups = list(motions), list(groups)
    if len(groups) != len(motions):
        raise MotionTensorError(f"align_motions: {len(groups)} groups for {len(motions)} motions")
    chosen = dict(reference) if isinstance(reference, Mapping) else {groups[int(reference)]: int(reference)}
    for group in dict.fromkeys(groups):
        if group in chosen:
            continue
        members = [k for k, g in enumerate(groups) if g == group]
        durations = np.array([_duration(motions[k]) for k in members])
        median = np.median(durations)
        chosen[group] = members[int(np.argmin(np.abs(np.log(durations / median))))]
    return chosen


def _stretched(times: np.ndarray, n_frames: int) -> np.ndarray:
    """A time map over ``len(times)`` frames spread evenly over ``n_frames``, smoothly (a monotone
    cubic keeps it strictly increasing and its rate continuous, where straight pieces would kink it)."""
    if len(times) == n_frames:
        return times
    if len(times) == 1:
        return np.full(n_frames, times[0])
    stretched = PchipInterpolator(np.linspace(0.0, 1.0, len(times)), times)(np.linspace(0.0, 1.0, n_frames))
    stretched[[0, -1]] = times[[0, -1]]
    return stretched


def align_motions(motions: Sequence[Motion], reference: "int | Motion | Mapping" = 0,
                  features: "str | Sequence[str] | Callable | Sequence[np.ndarray]" = "auto",
                  group_size: "int | None | str" = 3, levels: int = 6,
                  coarsest_hz: float = 4.0, groups: "Sequence[Hashable] | None" = None,
                  n_frames: int | None = None, fps: float | None = None) -> list[Motion]:
    """Time-warp a set of motions onto a reference (paper §3.2), or each group onto its own.

    Each motion's features are aligned to its reference's features by
    :func:`~motion_tensor.warping.multiscale_dtw_path` and the motion is
    warped with :func:`warp_to_reference`, so all results have the
    reference's frame count and rate.  With ``groups``, each group is warped
    onto a reference of its own (:func:`group_references`) and then stretched
    evenly onto the longest group reference's frame count, so that no group
    loses samples and all results share one frame count (their time maps
    keep each clip's own timing).

    Parameters
    ----------
    motions : sequence of Motion
        At the reference's frame rate (resample first otherwise).
    reference : int, Motion or mapping
        Index into ``motions`` or a separate clip; with ``groups``, an index
        is its own group's reference and a mapping ``{group: index or Motion}``
        gives groups theirs (the others take :func:`group_references`'s).
    features : str, list of str, callable or list of arrays
        ``"auto"`` (the preset the paper chooses for the clips' motion class,
        :func:`motion_tensor.physics.features.feature_preset_for`), a feature
        spec of :func:`motion_tensor.physics.motion_features` (``"full"``,
        ``"walking"``, ``["com_acc", "L:left_foot"]``, ...), a function
        ``motion -> (F, d)`` array, or one precomputed array per motion (the
        separate references' appended last, in order, when references are Motions).
    group_size : int, None or "auto"
        Scale each frame's consecutive blocks of this many feature columns to
        unit length before the cosine cost, so that every feature weighs the
        same; None keeps the raw vectors, whose cosine is the paper's cost.
        Default 3: on the HDM05 pairs of the paper's preset classes it finds the exact DTW optimum
        more often (97.3 % against 93.2 %) with a smaller pose distance (``benchmarks/features.py``);
        arrays and callables whose columns are not 3-vectors need ``None``.
        ``"auto"`` is :func:`motion_tensor.physics.features.feature_group_size`
        of a feature spec: None for the paper's presets (``"walking"``,
        ``"grabbing"``, ``"grabbing_left"``, ``"cartwheel"``, as ``"auto"``
        features choose them), 3 (the 3-vectors of
        :func:`motion_tensor.physics.motion_features`) for ``"full"`` and
        feature lists; None for callables and arrays.  ``group_size=3``
        unit-scales a paper preset's vectors too (``benchmarks/features.py``
        compares both on every same-class pair of the HDM05 clips).
    levels, coarsest_hz
        Passed to :func:`~motion_tensor.warping.multiscale_dtw_path`.
    groups : sequence of hashable, optional
        One key per motion (e.g. :func:`reference_groups`); None: one reference for all.
    n_frames : int, optional
        The frame count the warped clips are stretched onto; default the longest
        reference's among the groups (a model's, to warp a new clip as its cells were).
    fps : float, optional
        The rate the results go on to (a tensor's 30 Hz): when the reference's rate is a whole
        multiple of it, the clips are sampled only at the frames that
        :func:`~motion_tensor.preprocess.resample` to it keeps (every fourth of 120 Hz), at
        that rate; at other rates they stay at the reference's, for ``resample`` to take on.

    Returns
    -------
    list of Motion
        The warped motions, in input order; ``metadata["warping_path"]`` and
        ``metadata["warping_cost"]`` record each alignment onto its reference
        (the reference itself maps onto itself), ``metadata["warping_times"]``
        the source frame at each of the ``n_frames`` frames at the reference's rate (with
        ``fps``, the results are their every ``rate / fps``-th), ``metadata["warping_reference"]``
        the reference's name and ``metadata["warping_reference_frames"]`` its
        frame count, ``metadata["warping_features"]`` the
        feature spec (``"auto"`` resolved; None for callables and arrays) and
        ``metadata["warping_group_size"]`` the group size (``"auto"``
        resolved; None: raw vectors).
    """
    motions = list(motions)
    if groups is None:
        if isinstance(reference, Mapping):
            raise MotionTensorError("align_motions: references per group need groups")
        groups = [None] * len(motions)
        reference = {None: reference}
    else:
        groups = list(groups)
    if not isinstance(reference, Mapping):
        if isinstance(reference, Motion):
            if len(set(groups)) > 1:
                raise MotionTensorError("align_motions: a separate reference clip with several groups "
                                        "must say its group ({group: clip})")
            reference = {groups[0] if groups else None: reference}
        else:
            if not (-len(motions) <= int(reference) < len(motions)):
                raise MotionTensorError(f"align_motions: reference index {reference} is out of range "
                                        f"for {len(motions)} motions")
            reference = {groups[int(reference)]: int(reference) % len(motions)}
    clips = list(motions)
    ref_index = {}
    for group, chosen in reference.items():
        if isinstance(chosen, Motion):
            ref_index[group] = len(clips)
            clips.append(chosen)
        elif not (-len(motions) <= int(chosen) < len(motions)):
            raise MotionTensorError(f"align_motions: reference index {chosen} is out of range "
                                    f"for {len(motions)} motions")
        else:
            ref_index[group] = int(chosen) % len(motions)
    ref_index.update({g: i for g, i in group_references(motions, groups, ref_index).items()
                      if g not in ref_index})
    refs = {group: clips[index] for group, index in ref_index.items()}
    rate = next(iter(refs.values())).fps
    for clip in clips:
        if not same_rate(clip.fps, rate):
            raise MotionTensorError(f"align_motions: {clip.name!r} runs at {clip.fps} fps, the "
                                    f"reference {next(iter(refs.values())).name!r} at {rate}; resample first")
    if isinstance(features, str) and features == "auto":
        features = _physics().feature_preset_for(clips)
    arrays = _feature_arrays(clips, features)
    if group_size == "auto":
        group_size = _physics().feature_group_size(features) if _is_spec(features) else None
    if group_size is not None:
        arrays = [_blocks(a, int(group_size), c.name, unit=True) for a, c in zip(arrays, clips)]
    elif _is_spec(features):   # the 3-vectors of physics features: still ones are rounding
        arrays = [_blocks(a, 3, c.name, unit=False) for a, c in zip(arrays, clips)]
    if n_frames is None:
        n_frames = max(refs[g].n_frames for g in set(groups)) if motions else 0
    elif int(n_frames) < 1:
        raise MotionTensorError(f"align_motions: n_frames must be at least 1, got {n_frames}")
    # Only the frames a resample to fps would keep (it slerps them by 0): the same samples, without
    # its two normalisations.  Their signs are the source's continuous track's; continuity matters
    # only between neighbouring kept frames, which consistent_quaternions compares (issue 21).
    step = int(rate / fps) if fps is not None and float(rate / fps).is_integer() else 1
    aligned = []
    for index, (motion, group) in enumerate(zip(motions, groups)):
        ref = refs[group]
        path, cost = multiscale_dtw_path(arrays[index], arrays[ref_index[group]], fps=rate,
                                         levels=levels, coarsest_hz=coarsest_hz)
        path = _check_path(path, motion.n_frames, ref.n_frames, motion.name)
        times = _stretched(time_map(path, motion.n_frames, ref.n_frames, rate), int(n_frames))
        warped = _sampled_along(motion, times, rate, path, step)
        warped.metadata.update(warping_cost=cost, warping_reference=ref.name,
                               warping_reference_frames=ref.n_frames,
                               warping_features=features if _is_spec(features) else None,
                               warping_group_size=group_size)
        aligned.append(warped)
    return aligned
