"""Motion tensors: aligned clips stacked over technical and natural modes.

:func:`build_tensor` groups labelled motions into the grid of their natural
modes (actor, style, repetition, ...), aligns them to a reference clip and
stacks their per-frame DOF vectors into a dense array (Krüger et al. 2008,
§2 and §4.2).  :class:`MotionTensor` holds that array with its mode names
and labels, and turns any cell (or any array in the tensor's layout, such as
a model's reconstruction) back into a :class:`~motion_tensor.Motion`.

The pose representations (quaternion, Euler) are :mod:`motion_tensor.tensor.representation`'s.

Examples
--------
>>> from motion_tensor.synthetic import synthetic_motions
>>> tensor = build_tensor(synthetic_motions(n_actors=2, n_styles=2, n_repetitions=2), align=None)
>>> tensor.modes, tensor.data.shape
(('frame', 'dof', 'actor', 'style', 'repetition'), (60, 119, 2, 2, 2))
>>> tensor.motion({"actor": "A1", "style": "grab", "repetition": 2}).labels["actor"]
'A1'
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from ..errors import MissingCellsError, MotionTensorError
from ..glitches import Glitch, repair_glitches as repaired_clip
from ..signs import consistent_quaternions
from ..skeleton import Motion, Skeleton
from ..physics.features import feature_preset_for
from ..preprocess import at_rate, normalize_root, orientation_filter, resample
from ..retarget import find_bone_map, retarget as retarget_motion
from .imputation import impute_missing
from .motion_tensor import TECHNICAL_MODES, MotionTensor, Preparation
from .representation import REPRESENTATIONS, Representation
from .takes import choose_takes
from .timing import source_times
from ..warping.align import reference_groups

__all__ = ["build_tensor", "MotionTensor", "Preparation", "Representation", "build_report"]

def _label_key(value: Any):
    # Sort numbers numerically and everything else as text, numbers first.
    return (0, value, "") if isinstance(value, (int, float, np.integer, np.floating)) \
        else (1, 0, str(value))


def _named_features(features) -> bool:
    """Whether ``features`` is a feature spec by name (a preset or a list of names), which a
    tensor can record."""
    return isinstance(features, str) or (isinstance(features, (list, tuple))
                                         and all(isinstance(f, str) for f in features))


def _paper_alignment(motions: list[Motion], reference: int, features, group_size: int | None | str,
                     groups: list[int] | None, fps: float | None
                     ) -> tuple[list[Motion], dict[int, int], list[Motion]]:
    """The paper's preprocessing up to the warping (§4.2): filter, time-warp to the reference (each of
    ``groups`` to its own; sampled at ``fps``'s frames where the rates allow, see
    :func:`~motion_tensor.warping.align_motions`), root-normalise; ``{group: its reference's index}``
    (None: the one group); and the filtered clips (the tensor keeps its references so).

    The steps of :func:`motion_tensor.preprocess.preprocess` in its order,
    run on the whole set so the reference is filtered once.
    """
    from ..warping.align import align_motions, group_references
    filtered = [orientation_filter(m) for m in motions]
    references = {None: reference} if groups is None else group_references(filtered, groups, reference)
    return [normalize_root(m) for m in align_motions(filtered, reference=references if groups else reference,
                                                     features=features, group_size=group_size,
                                                     groups=groups, fps=fps)], references, filtered


def build_tensor(motions: Sequence[Motion], modes: Sequence[str] = ("actor", "style", "repetition"),
                 layout: str = "frame_dof", representation: str = "quaternion", reference: int | str = 0,
                 features="auto", n_frames: int | None = None, fps: float | None = 30.0,
                 fill: str | None = None,
                 align: Callable[[list[Motion], int], list[Motion]] | str | None = "dtw",
                 impute_ranks: Sequence[int | None] | None = None, *,
                 skeleton: Skeleton | None = None, retarget: bool = True,
                 group_size: int | None | str = 3, takes: str = "common",
                 repair_glitches: bool = True, references: str = "auto") -> MotionTensor:
    """Stack labelled motions into a :class:`MotionTensor`.

    Parameters
    ----------
    motions : sequence of Motion
        Clips with ``labels`` for every mode in ``modes`` (as
        :func:`motion_tensor.load_many` gives them).  Clips sharing the
        joint layout (names, parents, channels) of the model's skeleton are
        taken as they are (bone lengths may differ); clips on other rigs are
        retargeted onto it (see ``retarget``).  Clips at another frame rate
        than the reference clip's (keys at a scene's 24 fps beside a
        capture's 120) are resampled to the reference's before aligning.
    modes : sequence of str
        The natural modes, in axis order.  Their values are sorted.  A mode
        with a single value is kept as an axis of size 1: it costs nothing
        (rank 1), keeps every cell's labels explicit and lets tensors of one
        class and of several classes be handled alike.
    layout : {"frame_dof", "data"}
        ``"frame_dof"``: modes ``("frame", "dof", *modes)``; ``"data"``: modes
        ``("data", *modes)`` with frame x DOF flattened frame-major.
    representation : {"quaternion", "euler"}
        See the module docstring.
    reference : int or str
        The clip everything is aligned to: an index into ``motions`` or a
        clip name.  It must be among the takes kept (see ``takes``).
    features
        Feature spec for the time warping (:func:`motion_tensor.physics.motion_features`);
        ``"auto"`` takes the paper's preset for the clips' motion class
        (:func:`motion_tensor.physics.features.feature_preset_for`).  The spec
        used is kept in ``tensor.preparation.features``.
    group_size : int, None or "auto"
        The warping's unit scaling of the feature vectors
        (:func:`motion_tensor.warping.align_motions`), by default 3 (unit-scaled); ``"auto"`` keeps the
        raw vectors of the paper's presets (its cosine cost) and unit-scales
        the 3-vectors of ``"full"`` and of feature lists; 3 unit-scales any
        spec's 3-vectors, None none.  With ``align="dtw"`` the value used is
        kept in ``tensor.preparation.group_size``.
    n_frames : int, optional
        Resample the aligned clips to exactly this many frames.
    fps : float or None
        Otherwise resample the aligned clips to this rate (the paper's
        30 Hz by default; clips already at it are left alone); None keeps
        the aligned rate.
    fill : {None, "impute"}
        Missing grid cells raise an error listing them (``None``), or are
        filled by low-rank imputation (:func:`~motion_tensor.tensor.imputation.impute_missing`).
    takes : {"common", "all"}
        When actors recorded a style a different number of times:
        ``"common"`` keeps the first k takes of every group (k the fewest a
        group has, :func:`~motion_tensor.tensor.takes.choose_takes`, as the
        Blender extension's Build does), so only groups without any take
        are missing cells; ``reference["takes"]`` says what was kept and
        ``reference["unused"]`` names the clips left out.  ``"all"`` keeps
        every clip, so fewer takes are missing cells too (refused, or
        imputed with ``fill="impute"``).
    align : "dtw", None or callable
        ``"dtw"`` runs the paper's preprocessing and multiscale-DTW alignment
        (orientation filter, :func:`motion_tensor.warping.align_motions`
        on ``features``, root normalisation); ``None`` takes the
        clips as they are (they must have equal lengths); a callable
        ``align(motions, reference_index) -> motions`` replaces the step.
    impute_ranks : sequence, optional
        Ranks of the imputation model (one per tensor axis), see
        :func:`~motion_tensor.tensor.imputation.impute_missing`.
    skeleton : Skeleton, optional
        The rig the model is built on; default the reference clip's.
    retarget : bool
        Clips whose joint layout differs from ``skeleton``'s are retargeted
        onto it (:func:`motion_tensor.retarget`, with
        :func:`motion_tensor.retarget.find_bone_map`'s map, from each rig's
        rest pose) before preprocessing; ``reference["retargeted"]`` lists them
        (clip name: source root joint) and ``reference["bone_maps"]`` gives the
        map's summary per source rig.  False refuses clips on another layout than the
        first clip's.
    references : {"auto", "one", "per_style"}
        With ``align="dtw"``: styles whose median durations differ by more than
        :data:`~motion_tensor.warping.align.DURATION_RATIO` (different motion classes: a hop and
        a jog) are each warped onto a reference of their own (``"auto"``; the given ``reference``
        keeps its style's group, the others take their take nearest the group's median duration)
        and stretched evenly onto the longest group reference's frame count, so that no style
        loses samples; ``warp_times`` keeps each cell's own timing.  ``"per_style"`` gives every
        style its own reference, ``"one"`` warps all onto ``reference``.  Recorded in
        ``tensor.preparation.references``, the groups in ``reference["references"]``.
    repair_glitches : bool
        Take capture glitches out of each clip first, at its own rate
        (:func:`motion_tensor.repair_glitches`); ``reference["repairs"]`` lists
        them per clip (:meth:`Glitch.to_dict <motion_tensor.glitches.Glitch.to_dict>`).

    Quaternion tensors make each clip's track continuous, turn a joint that
    sits more than 120° about its bone from the other clips' back (its limb
    kept where it is; ``reference["aligned_twists"]`` lists clip: [joint,
    degrees]) and give each cell one sign per joint, against a robust mean of
    all cells (:func:`consistent_quaternions`).  :func:`build_report` puts
    both in words.

    Returns
    -------
    MotionTensor

    Raises
    ------
    MotionTensorError
        Unlabelled clips, two clips in one cell, missing cells (without
        ``fill``), clips on different skeleton layouts (without
        ``retarget``) or whose landmarks have no partner on ``skeleton``,
        unequal lengths.
    """
    modes = tuple(modes)
    motions = _checked_clips(list(motions), modes, layout, representation, fill)
    motions, reference_index, selection, unused = _kept_takes(motions, modes, reference, takes)
    repairs = {}
    if repair_glitches:
        motions = [repaired_clip(m) for m in motions]
        repairs = {m.name: m.metadata["glitches_repaired"] for m in motions
                   if m.metadata.get("glitches_repaired")}
    motions, retargeted, bone_maps = _on_one_rig(motions, reference_index, skeleton, retarget, representation)
    labels, cell_of, observed = _grid(motions, modes, fill)

    if isinstance(features, str) and features == "auto":
        features = feature_preset_for(motions)
    groups = reference_groups(motions, "style", references) \
        if align == "dtw" and ("style" in modes or references == "per_style") else None
    if align == "dtw":
        warped, group_refs, filtered = _paper_alignment(motions, reference_index, features, group_size, groups,
                                                        fps if n_frames is None else None)
    elif align is None:
        warped = motions
    elif callable(align):
        warped = list(align(motions, reference_index))
    else:
        raise MotionTensorError(f"align must be 'dtw', None or a callable, got {align!r}")
    aligned = _resampled(warped, n_frames, fps)
    stacked, turned = _stacked(aligned, reference_index, Representation(motions[0].skeleton, representation),
                               cell_of, observed.shape)
    frames = stacked.shape[0]
    skeletons, cell_skeleton, names = _cell_sources(motions, cell_of, observed, reference_index)
    if fill == "impute" and not observed.all():
        stacked, _ = impute_missing(stacked, observed, impute_ranks)
    data = stacked if layout == "frame_dof" else stacked.reshape((-1,) + observed.shape)

    ref = motions[reference_index]
    reference_info = {"name": ref.name, "labels": dict(ref.labels), "source_frames": ref.n_frames,
                      "source_fps": ref.fps, "n_frames": frames, "fps": aligned[reference_index].fps}
    if selection.per_group is not None:
        reference_info["takes"] = selection.summary()
        reference_info["unused"] = unused
    if retargeted:
        reference_info["retargeted"] = retargeted
        reference_info["bone_maps"] = bone_maps
    reference_info["repairs"] = repairs
    reference_info["aligned_twists"] = {m.name: [list(t) for t in turns]
                                        for m, turns in zip(motions, turned) if turns}
    # How the clips were prepared, so that new clips can be prepared the same way (analysis).
    preparation = Preparation(
        align=align if align in ("dtw", None) else "custom",
        features=(tuple(features) if isinstance(features, (list, tuple)) else features)
        if _named_features(features) else None,
        # how the warping weighed the features, for clips aligned later
        group_size=warped[reference_index].metadata["warping_group_size"] if align == "dtw" else None,
        repair_glitches=bool(repair_glitches),
        references=("one" if groups is None else references) if align == "dtw" else None)
    warp_times = np.zeros((frames,) + observed.shape)
    cell_axes = tuple(np.array(cell_of).T)
    warp_times[(slice(None),) + cell_axes] = np.stack(
        [source_times(m, a, frames) for m, a in zip(motions, warped)], axis=-1)
    if fill == "impute" and not observed.all():   # an imputed cell takes its group reference's timing
        group_of_style = {m.labels["style"]: g for m, g in zip(motions, groups)} if groups else {}
        for cell in zip(*np.nonzero(~observed)):
            group = group_of_style.get(dict(zip(modes, (labels[m][k] for m, k in zip(modes, cell)))).get("style"))
            source = cell_of[reference_index if group is None else group_refs[group]]
            warp_times[(slice(None),) + tuple(cell)] = warp_times[(slice(None),) + source]
    group_references = {}
    if groups is not None:
        group_references = {motions[i].name: filtered[i] for i in group_refs.values()}
        reference_info["references"] = _reference_groups_facts(motions, groups, group_refs)
    return MotionTensor(data, modes, labels, skeletons, cell_skeleton, representation, layout,
                        fps=aligned[reference_index].fps, observed=observed, reference=reference_info,
                        names=names, warp_times=warp_times,
                        reference_motion=filtered[reference_index] if align == "dtw" else None,
                        group_references=group_references, preparation=preparation)


def _reference_groups_facts(motions: list[Motion], groups: list[int], group_refs: dict[int, int]) -> dict:
    """``reference["references"]``: per group of styles warped onto a reference of its own, its styles,
    its reference clip and the group's median duration."""
    return {"mode": "style", "groups": [
        {"styles": sorted({m.labels["style"] for m, g in zip(motions, groups) if g == group}, key=_label_key),
         "name": motions[index].name, "labels": dict(motions[index].labels),
         "source_frames": motions[index].n_frames, "source_fps": motions[index].fps,
         "median_seconds": float(np.median([(m.n_frames - 1) / m.fps
                                           for m, g in zip(motions, groups) if g == group]))}
        for group, index in sorted(group_refs.items())]}


def _checked_clips(motions: list[Motion], modes: tuple[str, ...], layout: str, representation: str,
                   fill: str | None) -> list[Motion]:
    """``motions``, once the options and every clip's labels are known to be usable."""
    if not motions:
        raise MotionTensorError("build_tensor needs at least one motion")
    if layout not in TECHNICAL_MODES:
        raise MotionTensorError(f"layout must be one of {tuple(TECHNICAL_MODES)}, got {layout!r}")
    if representation not in REPRESENTATIONS:
        raise MotionTensorError(f"representation must be one of {REPRESENTATIONS}, got {representation!r}")
    if fill not in (None, "impute"):
        raise MotionTensorError(f"fill must be None or 'impute', got {fill!r}")
    if len(set(modes)) != len(modes) or set(modes) & {"frame", "dof", "data"}:
        raise MotionTensorError(f"natural modes {modes} must be distinct and not technical mode names")
    unlabelled = [f"{m.name or i} (has {sorted(m.labels)})" for i, m in enumerate(motions)
                  if any(mode not in m.labels for mode in modes)]
    if unlabelled:
        raise MotionTensorError(f"motions lack labels for modes {modes}: {', '.join(unlabelled)}")
    return motions


def _kept_takes(motions: list[Motion], modes: tuple[str, ...], reference: int | str, takes: str):
    """``(kept clips, the reference's index among them, the TakeSelection, names of the clips left out)``."""
    reference_index = _reference_index(motions, reference)
    selection = choose_takes([m.labels for m in motions], modes, takes)
    unused = [motions[i].name or f"motion {i}" for i in selection.unused]
    if reference_index not in selection.kept:
        raise MotionTensorError(f"reference clip {unused[selection.unused.index(reference_index)]!r} is "
                                f"among the takes left unused ({selection.summary()}); choose another "
                                "reference or pass takes='all'")
    return [motions[i] for i in selection.kept], selection.kept.index(reference_index), selection, unused


def _on_one_rig(motions: list[Motion], reference_index: int, skeleton: Skeleton | None, retarget: bool,
                representation: str) -> tuple[list[Motion], dict, dict]:
    """The clips on one joint layout at the reference's rate, the retargeted ones and the bone maps used
    (see :func:`build_tensor`'s ``retarget``)."""
    if retarget:
        motions, retargeted, bone_maps = _onto_one_skeleton(
            motions, motions[reference_index].skeleton if skeleton is None else skeleton,
            channels=representation == "euler")
    elif skeleton is not None:
        raise MotionTensorError("build_tensor: a chosen skeleton needs retarget=True")
    else:
        retargeted, bone_maps = {}, {}
        _refuse_other_layouts(motions, representation)
    rate = motions[reference_index].fps
    return [at_rate(m, rate) for m in motions], retargeted, bone_maps


def _grid(motions: list[Motion], modes: tuple[str, ...], fill: str | None):
    """``(labels per mode, each clip's cell, the recorded cells)``; two clips in one cell, or missing cells
    without ``fill``, are refused."""
    labels = {mode: sorted({m.labels[mode] for m in motions}, key=_label_key) for mode in modes}
    grid = tuple(len(labels[mode]) for mode in modes)
    cell_of = [tuple(labels[mode].index(m.labels[mode]) for mode in modes) for m in motions]
    occupant: dict[tuple, int] = {}
    for i, cell in enumerate(cell_of):
        if cell in occupant:
            raise MotionTensorError(
                f"motions {motions[occupant[cell]].name!r} and {motions[i].name!r} both have labels "
                f"{dict(zip(modes, (labels[m][k] for m, k in zip(modes, cell))))}; one motion per cell")
        occupant[cell] = i
    observed = np.zeros(grid, bool)
    observed[tuple(np.array(cell_of).T)] = True
    if fill is None and not observed.all():
        missing = [dict(zip(modes, (labels[m][k] for m, k in zip(modes, idx))))
                   for idx in zip(*np.nonzero(~observed))]
        raise MissingCellsError(missing, observed.size)
    return labels, cell_of, observed


def _resampled(aligned: list[Motion], n_frames: int | None, fps: float | None) -> list[Motion]:
    """The aligned clips at ``n_frames`` frames, or else at ``fps``; they must end up equally long."""
    if n_frames is not None:
        aligned = [resample(m, n_frames=int(n_frames)) for m in aligned]
    elif fps is not None:
        aligned = [at_rate(m, fps) for m in aligned]
    lengths = {m.n_frames for m in aligned}
    if len(lengths) != 1:
        raise MotionTensorError(f"aligned motions must have equal lengths, got frame counts "
                                f"{sorted(lengths)}; align them or pass align='dtw'")
    return aligned


def _stacked(aligned: list[Motion], reference_index: int, codec: Representation, cell_of: list[tuple],
             grid: tuple[int, ...]) -> tuple[np.ndarray, list]:
    """``(F, D, n_1, ..., n_N)`` encodings in their cells (zeros elsewhere), and the calibration twists
    turned per clip (quaternions, :func:`consistent_quaternions`)."""
    turned = []
    if codec.kind == "quaternion":
        rotations, turned, _ = consistent_quaternions(np.stack([m.rotations for m in aligned]),
                                                      [m.skeleton for m in aligned])
        encoded = np.stack([codec.encode(m.copy(rotations=r)) for m, r in zip(aligned, rotations)])
    else:
        encoded = codec.align_to(np.stack([codec.encode(m) for m in aligned]),
                                 codec.encode(aligned[reference_index]))
    stacked = np.zeros((encoded.shape[1], codec.n_dofs) + grid)
    stacked[(slice(None), slice(None)) + tuple(np.array(cell_of).T)] = np.moveaxis(encoded, 0, -1)
    return stacked, turned


def _cell_sources(motions: list[Motion], cell_of: list[tuple], observed: np.ndarray, reference_index: int):
    """``(skeletons, each cell's skeleton index, each cell's clip name)``; imputed cells take the reference's
    skeleton."""
    skeletons, cell_skeleton = [], np.zeros(observed.shape, np.int64)
    for motion, cell in zip(motions, cell_of):
        if not any(motion.skeleton is s for s in skeletons):
            skeletons.append(motion.skeleton)
        cell_skeleton[cell] = next(k for k, s in enumerate(skeletons) if s is motion.skeleton)
    cell_skeleton[~observed] = cell_skeleton[cell_of[reference_index]]
    names = np.full(observed.shape, "", dtype=object)
    for motion, cell in zip(motions, cell_of):
        names[cell] = motion.name
    return skeletons, cell_skeleton, names


def _clip_group(name: str) -> str:
    """``HDM_bd_hopBothLegs1hops_*`` for ``HDM_bd_hopBothLegs1hops_001_120``: the clip name up to its take."""
    parts = name.split("_")
    numbered = [k for k, part in enumerate(parts) if part.isdigit()]
    return "_".join(parts[:numbered[0]]) + "_*" if numbered and numbered[0] > 0 else name


def build_report(tensor: MotionTensor) -> list[str]:
    """What building the tensor changed in its clips, one line per clip (or group of takes).

    ``"HDM_bk_depositFloorR_007_120: rfemur flip, frames 138–206, repaired"``;
    ``"HDM_bd_hopBothLegs1hops_*: lwrist turned ~160° about the bone against the other clips; aligned"``;
    styles of different durations on references of their own: ``"hopBothLegs1hops (0.75 s), throwBasketball
    (3.21 s): styles more than 2x apart in duration, each warped onto a reference of its own
    (HDM_bd_hopBothLegs1hops_001_120, HDM_bk_throwBasketball_005_120)"``.
    """
    lines = []
    groups = tensor.reference.get("references", {}).get("groups", [])
    if groups:
        from ..warping.align import DURATION_RATIO
        lines.append(", ".join(f"{'+'.join(map(str, g['styles']))} ({g['median_seconds']:.2f} s)" for g in groups)
                     + (f": styles more than {DURATION_RATIO:g}x apart in duration"
                        if tensor.preparation.references == "auto" else ": styles")
                     + f", each warped onto a reference of its own ({', '.join(g['name'] for g in groups)})")
    for name, glitches in tensor.reference.get("repairs", {}).items():
        lines.append(f"{name}: " + "; ".join(Glitch(**g).describe() for g in glitches) + ", repaired")
    groups: dict[tuple[str, str], dict[str, float]] = {}
    for name, turns in tensor.reference.get("aligned_twists", {}).items():
        for joint, degrees in turns:
            groups.setdefault((_clip_group(name), joint), {})[name] = abs(float(degrees))
    for (group, joint), clips in groups.items():
        angles = list(clips.values())
        lines.append(f"{group if len(clips) > 1 else next(iter(clips))}: {joint} turned ~{np.mean(angles):.0f}° about the bone against the other "
                     f"clips; aligned")
    return lines


def _refuse_other_layouts(motions: list[Motion], representation: str) -> None:
    first = motions[0].skeleton
    for m in motions:
        differences = first.layout_differences(m.skeleton, channels=representation == "euler")
        if differences:
            raise MotionTensorError(
                f"motion {m.name!r} cannot share a tensor with {motions[0].name!r}: "
                f"{'; '.join(differences)}; build from clips of one joint layout"
                + (" and the same rotation channels (or use the quaternion representation)"
                   if representation == "euler" else "")
                + ", e.g. by retargeting the other clips first (motion_tensor.retarget)")


def _onto_one_skeleton(motions: list[Motion], skeleton: Skeleton, channels: bool
                       ) -> tuple[list[Motion], dict[str, str], dict[str, str]]:
    """The clips on ``skeleton``'s joint layout, those on other rigs retargeted onto it.

    Clips already of its layout (with its rotation channels if ``channels``:
    the Euler representation encodes them) are returned as they are; the others
    are retargeted (frame for frame, at their own rate).  Returns the clips,
    ``{clip name: source root joint}`` of the retargeted ones and the bone-map
    summary per source rig.
    """
    if not isinstance(skeleton, Skeleton):
        raise MotionTensorError(f"skeleton must be a Skeleton, got {type(skeleton).__name__}")
    maps = []  # (rig, its bone map): rigs of one layout share the map found on their first clip
    out, retargeted, summaries = [], {}, {}
    for m in motions:
        if m.skeleton is skeleton or not skeleton.layout_differences(m.skeleton, channels=channels):
            out.append(m)
            continue
        found = next((found for rig, found in maps
                      if not rig.layout_differences(m.skeleton, channels=channels)), None)
        if found is None:
            found = find_bone_map(m, skeleton)
            maps.append((m.skeleton, found))
        if found.unmapped_landmarks:
            raise MotionTensorError(
                f"motion {m.name!r} cannot be retargeted onto the model's skeleton (root "
                f"{skeleton.names[0]!r}, {skeleton.n_joints} joints): landmarks without a partner: "
                f"{', '.join(found.unmapped_landmarks)}; leave the clip out, or retarget it "
                f"yourself with an edited bone map (motion_tensor.retarget)")
        out.append(retarget_motion(m, skeleton, found))
        retargeted[m.name] = m.skeleton.names[0]
        summaries.setdefault(f"{m.skeleton.names[0]} ({m.skeleton.n_joints} joints)", found.summary())
    return out, retargeted, summaries


def _reference_index(motions: list[Motion], reference: int | str) -> int:
    if isinstance(reference, str):
        names = [m.name for m in motions]
        if reference not in names:
            raise MotionTensorError(f"reference clip {reference!r} is not among the motions {names}")
        return names.index(reference)
    index = int(reference)
    if not -len(motions) <= index < len(motions):
        raise MotionTensorError(f"reference index {index} is out of range for {len(motions)} motions")
    return index % len(motions)
