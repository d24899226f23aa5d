"""Reading and writing motion-capture files: one table of formats, one entry point.

:data:`FORMATS` has one row per file format: its suffixes, a description,
its reader and whether its files are clips or skeletons.  Everything that
dispatches on a file's type reads it: :func:`load` (one file by its
extension, labelled from its name), :func:`load_many` (a folder or a list
of files, repetitions ranked within the set, see
:mod:`motion_tensor.formats.naming`), the file-browser filters
(:func:`clip_file_filter`) and the folder scan (:func:`clip_paths`).  A new
format is one module and one row.

AMC clips need their ASF skeleton: :class:`SkeletonCache` finds it
(:func:`~motion_tensor.formats.asf_amc.find_skeleton`) or takes an explicit
``asf=``/``skeleton=``, and reads each ASF file once per batch, so clips of
one actor share one :class:`~motion_tensor.skeleton.Skeleton` object.

Examples
--------
>>> clip_file_filter()
'*.amc;*.bvh'
>>> format_of("walk.BVH").name
'BVH'
>>> import motion_tensor as mt
>>> clips = mt.load_many("../shared/mocap/hdm05/cut_amc/squat1Reps")     # doctest: +SKIP
>>> clips[0].labels                                                        # doctest: +SKIP
{'dataset': 'HDM05', 'actor': 'bd', 'style': 'squat1Reps', 'take': 1, 'repetition': 1}
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import MocapFormatError, MotionTensorError
from ..glitches import repair_glitches as repaired
from ..skeleton import Motion, Skeleton
from .asf_amc import find_skeleton, read_amc, read_asf
from .bvh import read_bvh, save_bvh
from .naming import clip_labels

__all__ = ["load", "load_many", "read_asf", "read_amc", "read_bvh", "save_bvh", "FileFormat",
           "FORMATS", "format_of", "clip_file_filter", "skeleton_file_filter", "clip_paths",
           "SkeletonCache", "rest_pose", "CLIP_SUFFIXES"]


@dataclass(frozen=True)
class FileFormat:
    """One row of the format table.

    Attributes
    ----------
    name : str
        Short name, as ``Motion.metadata["format"]`` spells it (upper case).
    suffixes : tuple of str
        File extensions, lower case with the dot.
    description : str
        What the files hold, for file browsers and messages.
    read : callable
        The reader: ``read(path, **options)`` returns a Motion for a clip
        format, a Skeleton for a skeleton format.
    kind : {"clip", "skeleton"}
        Clip files are animations; skeleton files are what clips of another
        format need (ASF for AMC) and load as a one-frame rest pose.
    options : frozenset of str
        The keyword options ``read`` takes among ``fps``, ``scale`` and
        ``skeleton``.
    needs_skeleton : bool
        Whether a clip needs a skeleton file (``skeleton=`` of ``read``),
        found by :class:`SkeletonCache`.
    """

    name: str
    suffixes: tuple[str, ...]
    description: str
    read: Callable
    kind: str
    options: frozenset = frozenset()
    needs_skeleton: bool = False

    def file_filter(self) -> str:
        """``"*.bvh"``: this format's glob patterns, ``;``-separated."""
        return ";".join(f"*{suffix}" for suffix in self.suffixes)


FORMATS: tuple[FileFormat, ...] = (
    FileFormat("AMC", (".amc",), "Acclaim motion (the frames of an ASF skeleton)", read_amc,
               "clip", frozenset({"fps", "skeleton"}), needs_skeleton=True),
    FileFormat("BVH", (".bvh",), "Biovision Hierarchy motion (skeleton and frames)", read_bvh,
               "clip", frozenset({"fps", "scale"})),
    FileFormat("ASF", (".asf",), "Acclaim skeleton", read_asf, "skeleton"),
)
"""The formats MotionTensor reads, one row each."""

CLIP_SUFFIXES = tuple(suffix for f in FORMATS if f.kind == "clip" for suffix in f.suffixes)
"""Extensions :func:`load_many` collects from a folder (skeleton files are not clips)."""


def format_of(path: str | os.PathLike) -> FileFormat:
    """The table row for ``path``'s extension (case-insensitive).

    Raises
    ------
    MocapFormatError
        The extension is not in :data:`FORMATS`; the message lists those that are.
    """
    suffix = Path(path).suffix.lower()
    for file_format in FORMATS:
        if suffix in file_format.suffixes:
            return file_format
    known = ", ".join(s for f in FORMATS for s in f.suffixes)
    raise MocapFormatError(f"unsupported file type {Path(path).suffix or '(none)'!r}: expected "
                           f"{known}", path)


def clip_file_filter() -> str:
    """Glob patterns of every clip format, ``;``-separated (a file browser's filter): ``"*.amc;*.bvh"``."""
    return ";".join(f.file_filter() for f in FORMATS if f.kind == "clip")


def skeleton_file_filter() -> str:
    """Glob patterns of every skeleton format, ``;``-separated: ``"*.asf"``."""
    return ";".join(f.file_filter() for f in FORMATS if f.kind == "skeleton")


class SkeletonCache:
    """The skeleton each clip needs, each skeleton file read once.

    Parameters
    ----------
    asf : str or os.PathLike, optional
        One skeleton file for every clip that needs one, instead of looking
        each clip's up with :func:`~motion_tensor.formats.asf_amc.find_skeleton`.
    skeleton : Skeleton, optional
        One skeleton object for every clip that needs one.

    Examples
    --------
    >>> cache = SkeletonCache()
    >>> cache.for_clip("walk.bvh") is None      # BVH files carry their own skeleton
    True
    """

    def __init__(self, asf: str | os.PathLike | None = None, skeleton: Skeleton | None = None):
        if asf is not None and skeleton is not None:
            raise MotionTensorError("pass asf= (a skeleton file) or skeleton= (a Skeleton), not both")
        self.asf = None if asf is None else Path(asf)
        self.skeleton = skeleton
        self._read: dict[Path, Skeleton] = {}

    def for_clip(self, path: str | os.PathLike) -> Skeleton | None:
        """The skeleton for the clip at ``path``, or ``None`` for formats that carry their own.

        Raises
        ------
        MocapFormatError
            The skeleton file cannot be found or read (the message names it).
        """
        if not format_of(path).needs_skeleton:
            return None
        if self.skeleton is not None:
            return self.skeleton
        return self.read(self.asf if self.asf is not None else find_skeleton(path))

    def read(self, path: str | os.PathLike) -> Skeleton:
        """The skeleton in the file at ``path``, read on first use."""
        key = Path(path).resolve()
        if key not in self._read:
            self._read[key] = format_of(path).read(path)
        return self._read[key]


def load(path: str | os.PathLike, skeleton: Skeleton | None = None, fps: float | None = None,
         scale: float | None = None) -> Motion:
    """Read a motion-capture file.

    Parameters
    ----------
    path : str or os.PathLike
        A file of a format in :data:`FORMATS` (``.amc``, ``.bvh``, ``.asf``;
        extension case-insensitive).  A skeleton file (ASF) gives a one-frame
        motion in its rest pose.
    skeleton : Skeleton, optional
        AMC only: the skeleton from :func:`read_asf`; by default the ASF
        next to the clip (see :func:`~motion_tensor.formats.asf_amc.find_skeleton`).
    fps : float, optional
        AMC: the frame rate when neither a ``:SAMPLES-PER-SECOND`` line nor
        an HDM05 name (``..._120``) states one (default 120, CMU's rate).
        BVH: replaces the file's ``Frame Time`` (needed when it is 0).
        ASF: the rate of the one-frame rest pose.
    scale : float, optional
        BVH only: metres per file unit; by default inferred from the
        skeleton's height.  ASF files declare their units.

    Returns
    -------
    Motion
        With ``labels`` parsed from the file name (``actor``, ``style``,
        ``take``, ``repetition`` 1 for a single clip; see
        :func:`~motion_tensor.formats.naming.clip_labels`).

    Raises
    ------
    MocapFormatError
        The file cannot be read, has an unknown extension or is malformed.
    MotionTensorError
        ``skeleton`` or ``scale`` passed for a format that does not use it.
    """
    motion = _read(Path(path), skeleton, fps, scale)
    motion.labels = {**clip_labels([motion.name])[0], **motion.labels}
    return motion


def _read(path: Path, skeleton: Skeleton | None, fps: float | None, scale: float | None,
          skeletons: SkeletonCache | None = None) -> Motion:
    """One file through its table row; a clip needing a skeleton gets it from ``skeletons``
    when given (else its reader finds it)."""
    file_format = format_of(path)
    for option, value in (("skeleton", skeleton), ("scale", scale)):
        if value is not None and option not in file_format.options:
            users = " and ".join(f.name for f in FORMATS if option in f.options)
            raise MotionTensorError(f"{path}: {option}= applies to {users} files, not to "
                                    f"{file_format.name} ({file_format.description})")
    if not path.is_file():
        raise MocapFormatError("cannot read: no such file", path)
    if file_format.kind == "skeleton":
        return rest_pose(file_format.read(path), fps=fps)
    if file_format.needs_skeleton and skeleton is None and skeletons is not None:
        skeleton = skeletons.for_clip(path)
    options = {"fps": fps, "skeleton": skeleton, "scale": scale}
    return file_format.read(path, **{k: options[k] for k in file_format.options})


def rest_pose(skeleton: Skeleton, fps: float | None = None) -> Motion:
    """A one-frame motion of ``skeleton`` in its rest pose (identity rotations)."""
    rotations = np.zeros((1, skeleton.n_joints, 4))
    rotations[..., 0] = 1.0
    source = skeleton.metadata.get("source")
    return Motion(skeleton=skeleton, fps=120.0 if fps is None else fps,
                  root_translation=skeleton.offsets[:1].copy(), rotations=rotations,
                  name=Path(source).stem if source else "rest", source=source,
                  metadata={"format": skeleton.metadata.get("format", ""),
                            "units": skeleton.metadata.get("units", ""), "rest_pose": True})


def clip_paths(paths_or_directory: str | os.PathLike | Iterable[str | os.PathLike]) -> list[Path]:
    """The clip files a :func:`load_many` argument names: a folder's clip files (suffixes in
    :data:`FORMATS`, recursively, sorted), a single file, or the given paths in their order."""
    if isinstance(paths_or_directory, (str, os.PathLike)):
        root = Path(paths_or_directory)
        if root.is_dir():
            return sorted(p for p in root.rglob("*")
                          if p.suffix.lower() in CLIP_SUFFIXES and p.is_file())
        return [root]
    return [Path(p) for p in paths_or_directory]


def load_many(paths_or_directory: str | os.PathLike | Iterable[str | os.PathLike], *,
              asf: str | os.PathLike | None = None, skeleton: Skeleton | None = None,
              on_error: Callable[[Path, MotionTensorError], None] | None = None,
              progress: Callable[[int, int], None] | None = None,
              repair_glitches: bool = False) -> list[Motion]:
    """Read a set of clips and label them together.

    Parameters
    ----------
    paths_or_directory : path or iterable of paths
        A folder (its clip files, recursively, in sorted order), one file, or
        a list of files.
    asf : str or os.PathLike, optional
        The skeleton file of every AMC clip, instead of each clip's own
        (found with :func:`~motion_tensor.formats.asf_amc.find_skeleton`).
    skeleton : Skeleton, optional
        The skeleton of every AMC clip (not with ``asf``).
    on_error : callable, optional
        ``on_error(path, error)`` for each file that cannot be read (``error``
        a :class:`~motion_tensor.errors.MotionTensorError`, usually a
        :class:`~motion_tensor.errors.MocapFormatError` naming the file and
        line); the other files still load.  One bad take in a folder of 30
        should not cost the user the other 29: the caller reports the bad
        ones (Blender's import lists them and offers cancelling the whole
        batch instead).  Raise from the callback to stop.  Without it the
        first bad file raises.
    progress : callable, optional
        ``progress(done, total)`` after each file, read or not.
    repair_glitches : bool
        Take each clip's capture glitches out (:func:`motion_tensor.repair_glitches`, what
        ``build_tensor`` does by default); a repaired clip's ``metadata["glitches_repaired"]``
        lists them, as a partly read file's ``metadata["warnings"]`` says what was not read,
        and :func:`motion_tensor.glitches.repair_report` puts them in words, per clip.  Off, the
        clips are as their files have them.

    Returns
    -------
    list of Motion
        The clips read, in the order of the paths (``Motion.source`` is each
        one's path).  Labels come from the file names; ``repetition`` is the
        1-based rank of a clip's take among the clips read of the same actor
        and style (HDM05 take numbers are global, so ``take`` keeps the number
        itself).  AMC clips that share a skeleton file share one
        :class:`Skeleton` object.

    Raises
    ------
    MocapFormatError
        Without ``on_error``: on the first file that cannot be read, or whose
        skeleton file cannot be found or read (the message names it).
    MotionTensorError
        ``asf`` and ``skeleton`` both given.
    """
    paths = clip_paths(paths_or_directory)
    skeletons = SkeletonCache(asf=asf, skeleton=skeleton)
    motions = []
    for done, path in enumerate(paths, 1):
        try:
            motions.append(_read(path, None, None, None, skeletons))
        except MotionTensorError as error:
            if on_error is None:
                raise
            on_error(path, error)
        if progress is not None:
            progress(done, len(paths))
    if repair_glitches:
        motions = [repaired(m) for m in motions]
    for motion, labels in zip(motions, clip_labels(m.name for m in motions)):
        motion.labels = {**labels, **motion.labels}
    return motions
