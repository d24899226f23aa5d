"""A folder of clips retargeted in one go: one result or one named skip per file.

:func:`retarget_files` reads each clip file (any format of the format table;
AMC clips find their ASF as :func:`~motion_tensor.formats.load_many` does,
each skeleton file read once), retargets it onto the target skeleton
(:func:`~motion_tensor.retarget.retarget`, feet fixed by default) and splits
its root motion (:func:`~motion_tensor.root_motion.root_motion`).  It yields
a :class:`BatchItem` per file as it goes, so a caller shows progress and
writes each result before the next file is read.  A file that cannot be read
or retargeted is a skip with its reason (the error's text, which names the
file or clip); it never stops the batch.  :func:`save_retargeted_bvh` writes
one result as a BVH file through :func:`~motion_tensor.files.atomic_write`,
so a failed write leaves no half-written file either.

``python -m motion_tensor retarget DIR --target RIG.bvh --out OUT`` is the
command-line face of both.

Examples
--------
>>> import motion_tensor as mt                                                    # doctest: +SKIP
>>> rig = mt.load("rig.bvh").skeleton                                            # doctest: +SKIP
>>> for item in mt.retarget_files("clips/", rig, root_motion="IN_PLACE"):        # doctest: +SKIP
...     print(item.path.name, item.reason or "retargeted")
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path

from .errors import MotionTensorError
from .formats import SkeletonCache, clip_paths, load
from .formats.bvh import save_bvh
from .retarget import BoneMap, find_bone_map, load_bone_map, retarget
from .root_motion import RootMotion, check_root_motion_mode
from .skeleton import Motion, Skeleton

__all__ = ["BatchItem", "retarget_files", "save_retargeted_bvh"]


@dataclass(frozen=True)
class BatchItem:
    """What became of one file of a batch.

    Attributes
    ----------
    path : Path
        The clip file.
    result : RootMotion or None
        The clip on the target skeleton with its root motion split (``result.motion``
        to key or write, ``result.object_translation``/``object_rotation`` for the
        object), or None when the file was skipped.
    reason : str or None
        Why the file was skipped, naming it.
    notes : tuple of str
        What the reader left out of a file it read in part (``"truncated, kept 100
        of 157 frames"``), for the summary.
    bone_map : dict of str to str
        ``{source joint: target joint}`` the file was retargeted with (the given map,
        else the one found for its skeleton): which target joints took its motion.
    """

    path: Path
    result: RootMotion | None = None
    reason: str | None = None
    notes: tuple[str, ...] = ()
    bone_map: dict = field(default_factory=dict)

    @property
    def skipped(self) -> bool:
        return self.result is None


def retarget_files(paths: "str | os.PathLike | Iterable[str | os.PathLike]", target: "Skeleton | Motion",
                   bone_map: "Mapping[str, str] | BoneMap | str | os.PathLike | None" = None, *,
                   fix_feet: bool = True, root_motion: str = "KEEP",
                   asf: str | os.PathLike | None = None) -> Iterator[BatchItem]:
    """Retarget every clip file of a folder (or the files given) onto ``target``, one at a time.

    Parameters
    ----------
    paths : path or iterable of paths
        A folder (its clip files, recursively, sorted), one file, or a list of files.
    target : Skeleton or Motion
        The rig to animate (a Motion's skeleton).
    bone_map : dict, BoneMap or path of a preset, optional
        ``{source joint: target joint}`` for every file (a file whose skeleton lacks
        its joints is skipped, saying which); default each file's
        :func:`~motion_tensor.retarget.find_bone_map`.
    fix_feet : bool
        Plant the target's feet where the source's touch the floor.
    root_motion : {"KEEP", "IN_PLACE", "OBJECT"}
    asf : path, optional
        The skeleton file of every AMC clip, instead of each clip's own.

    Returns
    -------
    iterator of BatchItem
        Per file, in order, made as the iterator is advanced: the result, or the
        reason it was skipped.

    Raises
    ------
    MotionTensorError
        On the call, before any file is read, for what no file can fix: ``root_motion`` is not a
        mode, ``target`` is not a skeleton, the bone-map preset cannot be read.
    """
    check_root_motion_mode(root_motion, "retarget_files")
    skeleton = target.skeleton if isinstance(target, Motion) else target
    if not isinstance(skeleton, Skeleton):
        raise MotionTensorError(f"retarget_files: the target must be a Skeleton or a Motion, got "
                                f"{type(target).__name__}")
    if isinstance(bone_map, (str, os.PathLike)):
        bone_map = load_bone_map(bone_map, target=skeleton)
    return _retargeted(clip_paths(paths), skeleton, bone_map, fix_feet, root_motion, SkeletonCache(asf=asf))


def _retargeted(paths: list[Path], target: Skeleton, bone_map, fix_feet: bool, root_motion: str,
                skeletons: SkeletonCache) -> Iterator[BatchItem]:
    for path in paths:
        try:
            motion = load(path, skeleton=skeletons.for_clip(path))
            pairs = find_bone_map(motion.skeleton, target) if bone_map is None else bone_map
            result = retarget(motion, target, pairs, fix_feet=fix_feet, root_motion=root_motion)
        except MotionTensorError as error:
            yield BatchItem(path, reason=_named(error, path))
            continue
        yield BatchItem(path, result, notes=_partial_read(motion),
                        bone_map=dict(pairs.pairs if isinstance(pairs, BoneMap) else pairs))


def save_retargeted_bvh(item: BatchItem, path: str | os.PathLike) -> None:
    """Write ``item``'s motion as a BVH file in the target rig's units (a BVH rig's, else metres).

    The object of ``'OBJECT'`` root motion has no place in a BVH file: such a result
    is refused (write the ``'KEEP'`` result instead, whose root carries the travel).

    Raises
    ------
    MotionTensorError
        The item was skipped or its root motion is ``'OBJECT'``.
    FileWriteError
        The file cannot be written (nothing is left at ``path`` then).
    """
    if item.result is None:
        raise MotionTensorError(f"{item.path}: skipped, nothing to write ({item.reason})")
    if item.result.mode == "OBJECT":
        raise MotionTensorError(f"{item.path}: a BVH file has no object to carry the travel of "
                                f"'OBJECT' root motion; write 'KEEP' (the root carries it) or 'IN_PLACE'")
    motion = item.result.motion
    save_bvh(motion, path, scale=float(motion.skeleton.metadata.get("scale", 1.0)))


def _named(error: MotionTensorError, path: Path) -> str:
    """The error's text, starting with the file's name unless it names the file already."""
    text = str(error)
    return text if path.name in text else f"{path.name}: {text}"


def _partial_read(motion: Motion) -> tuple[str, ...]:
    truncated = motion.metadata.get("truncated")
    if truncated:
        return (f"truncated, kept {truncated['kept']} of {truncated['declared']} frames",)
    return tuple(motion.metadata.get("warnings", ()))
