"""Blind A/B rating sessions: every (clip, ranks) pair once, in a seeded order, the original's side drawn.

:func:`rating_session` plans one; a :class:`RatingSession` saves to and loads
from JSON (:meth:`RatingSession.save`, :func:`load_session`).  A blind
session rated outside Blender is the key to the rater's sheet: it stays beside
the rater's folder (:func:`key_path`), never in it.
"""

from __future__ import annotations

import json
import math
import os
import secrets
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import MotionTensorError, quoted
from ..files import atomic_write, read_json
from ..tensor.ranks import format_ranks, parse_rank_setting
from .scale import CANNOT_TELL, GRADES

__all__ = ["SESSION_FORMAT", "SIDES", "RatingEntry", "RatingSession", "load_session", "model_clips",
           "rating_session", "key_path"]

#: How the key file beside a rater's folder ends: ``session/`` -> ``session.key.json``.
KEY_SUFFIX = ".key.json"
SESSION_FORMAT = "motion-tensor-rating-session"
SESSION_FORMAT_VERSION = 1
SIDES = ("A", "B")


@dataclass
class RatingEntry:
    """One pair of a session: a clip at one rank setting, and the rater's answer.

    ``original_side`` is where the original is shown ("A" left, "B" right);
    ``rating`` a key of :data:`RATING_SCALE` or of :data:`CANNOT_TELL`, or
    ``None`` until rated; ``seconds_watched`` how long the pair was watched.
    """

    clip: str
    ranks: dict[str, int]
    original_side: str
    rating: str | None = None
    seconds_watched: float = 0.0

    def to_dict(self) -> dict:
        return {"clip": self.clip, "ranks": dict(self.ranks), "original_side": self.original_side,
                "rating": self.rating, "seconds_watched": self.seconds_watched}

    @classmethod
    def from_dict(cls, data, where: str = "entry") -> "RatingEntry":
        if not isinstance(data, Mapping):
            raise MotionTensorError(f"{where}: expected an object with clip, ranks, original_side")
        missing = [k for k in ("clip", "ranks", "original_side") if k not in data]
        if missing:
            raise MotionTensorError(f"{where}: missing {', '.join(missing)}")
        unknown = sorted(map(str, set(data) - {"clip", "ranks", "original_side", "rating",
                                               "seconds_watched"}))
        if unknown:
            raise MotionTensorError(f"{where}: unknown field(s) {', '.join(map(quoted, unknown))}")
        clip, ranks, side = data["clip"], data["ranks"], data["original_side"]
        if not isinstance(clip, str) or not clip:
            raise MotionTensorError(f"{where}: clip must be a non-empty text, got {clip!r}")
        if not isinstance(ranks, Mapping) or not ranks or any(
                not isinstance(r, int) or isinstance(r, bool) or r < 1 for r in ranks.values()):
            raise MotionTensorError(f"{where}: ranks must map modes to whole numbers >= 1, got {ranks!r}")
        if side not in SIDES:
            raise MotionTensorError(f"{where}: original_side must be 'A' or 'B', got {side!r}")
        rating = data.get("rating")
        if rating is not None and rating != CANNOT_TELL[0] and rating not in GRADES:
            raise MotionTensorError(f"{where}: rating {rating!r} is not one of {', '.join(GRADES)}, "
                                    f"{CANNOT_TELL[0]} or null")
        seconds = data.get("seconds_watched", 0.0)
        if isinstance(seconds, bool) or not isinstance(seconds, (int, float)) or \
                not math.isfinite(seconds) or seconds < 0:
            raise MotionTensorError(f"{where}: seconds_watched must be a number >= 0, got {seconds!r}")
        return cls(clip, {str(m): int(r) for m, r in ranks.items()}, side, rating, float(seconds))


@dataclass
class RatingSession:
    """A planned rating session: who rates, how it was shuffled, and its pairs in showing order."""

    rater: str
    seed: int
    blind: bool
    entries: list[RatingEntry] = field(default_factory=list)

    @property
    def n_rated(self) -> int:
        return sum(entry.rating is not None for entry in self.entries)

    def progress(self, index: int) -> str:
        """``"7 / 24"`` for the pair at 0-based ``index``."""
        return f"{index + 1} / {len(self.entries)}"

    def to_dict(self) -> dict:
        return {"format": SESSION_FORMAT, "format_version": SESSION_FORMAT_VERSION,
                "rater": self.rater, "seed": self.seed, "blind": self.blind,
                "entries": [entry.to_dict() for entry in self.entries]}

    @classmethod
    def from_dict(cls, data, where: str = "session") -> "RatingSession":
        """The session :meth:`to_dict` describes; a foreign or damaged one raises, naming ``where``."""
        if not isinstance(data, Mapping) or data.get("format") != SESSION_FORMAT:
            raise MotionTensorError(f"{where}: not a MotionTensor rating session (expected format "
                                    f"{SESSION_FORMAT!r})")
        version = data.get("format_version")
        if not isinstance(version, int) or isinstance(version, bool) or version < 1:
            raise MotionTensorError(f"{where}: format_version must be a whole number >= 1, got {version!r}")
        if version > SESSION_FORMAT_VERSION:
            raise MotionTensorError(f"{where}: session format version {version} is newer than this "
                                    f"MotionTensor reads ({SESSION_FORMAT_VERSION}); update MotionTensor")
        rater, seed, blind, entries = (data.get(k) for k in ("rater", "seed", "blind", "entries"))
        if not isinstance(rater, str):
            raise MotionTensorError(f"{where}: rater must be a text, got {rater!r}")
        if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
            raise MotionTensorError(f"{where}: seed must be a whole number >= 0, got {seed!r}")
        if not isinstance(blind, bool):
            raise MotionTensorError(f"{where}: blind must be true or false, got {blind!r}")
        if not isinstance(entries, list):
            raise MotionTensorError(f"{where}: entries must be a list")
        parsed = [RatingEntry.from_dict(e, f"{where}: entry {k + 1}") for k, e in enumerate(entries)]
        seen: dict[tuple, int] = {}
        for number, entry in enumerate(parsed, start=1):
            key = pair_key(entry.clip, entry.ranks)
            if key in seen:
                raise MotionTensorError(f"{where}: entry {number} repeats entry {seen[key]} "
                                        f"({entry.clip} at {format_ranks(entry.ranks)})")
            seen[key] = number
        return cls(rater, seed, blind, parsed)

    def save(self, path: str | os.PathLike) -> None:
        """Write the session as JSON atomically (e.g. as the key file, :func:`key_path`)."""
        with atomic_write(path, "w") as file:
            json.dump(self.to_dict(), file, indent=1)
            file.write("\n")


def load_session(path: str | os.PathLike) -> RatingSession:
    """The session saved at ``path`` by :meth:`RatingSession.save`."""
    return RatingSession.from_dict(read_json(path, "the session"), where=os.fspath(path))


def pair_key(clip: str, ranks: Mapping[str, int]) -> tuple:
    """A (clip, ranks) pair independent of the order the ranks' modes were written in."""
    return clip, frozenset(ranks.items())


def clip_cells(model) -> dict[str, tuple[int, ...]]:
    """Clip name -> grid cell, for the recorded (not imputed) cells of a model's tensor."""
    tensor = model.tensor
    return {str(tensor.names[cell]): cell for cell in tensor.cells()
            if tensor.observed[cell] and tensor.names[cell]}


def model_clips(model) -> list[str]:
    """The names of the clips a model was built from (its recorded cells), in grid order."""
    return list(clip_cells(model))


def check_pairs(model, clips: Sequence[str], settings: Sequence[Mapping[str, int]]) -> None:
    known = clip_cells(model)
    missing = [clip for clip in clips if clip not in known]
    if missing:
        listed = ", ".join(list(known)[:8]) + (", ..." if len(known) > 8 else "")
        raise MotionTensorError(f"clip {quoted(missing[0])} is not a recorded clip of the model "
                                f"({len(known)} clips: {listed})")
    for number, ranks in enumerate(settings, start=1):
        parse_rank_setting(format_ranks(ranks), model, where=f"setting {number}")


def rating_session(clips: Sequence[str] | None, rank_settings: Sequence[Mapping[str, int]],
                   blind: bool = True, seed: int | None = None, rater: str = "",
                   model=None) -> RatingSession:
    """Plan a session rating every clip at every rank setting once.

    The pairs come in a random order drawn from ``seed``.  Blind sessions show
    the original as "A" on half the pairs and as "B" on the others (one side
    gets the odd pair), which half drawn from the seed, so the side tells the
    rater nothing; sessions that are not blind always show the original as "A".

    Parameters
    ----------
    clips : sequence of str, optional
        Clip names (:func:`model_clips`); ``None``: every clip of ``model``.
    rank_settings : sequence of mapping
        E.g. from :func:`parse_rank_settings`; modes not named keep full rank.
    blind : bool
    seed : int, optional
        Default: a fresh random seed, kept in the session so it can be replayed.
    rater : str
    model : MotionModel, optional
        When given, every clip must be a recorded clip of it and every rank
        within its mode's range.
    """
    if clips is None:
        if model is None:
            raise MotionTensorError("rating_session needs the clips, or the model to take all its clips")
        clips = model_clips(model)
    clips = list(clips)
    settings = [dict(ranks) for ranks in rank_settings]
    if not clips or not settings:
        raise MotionTensorError(f"a rating session needs clips and rank settings, got {len(clips)} "
                                f"clips and {len(settings)} settings")
    for clip in clips:
        if not isinstance(clip, str) or not clip:
            raise MotionTensorError(f"clip names must be non-empty texts, got {clip!r}")
    repeated = sorted({clip for clip in clips if clips.count(clip) > 1})
    if repeated:
        raise MotionTensorError(f"clips {', '.join(map(quoted, repeated[:5]))} are listed twice")
    for number, ranks in enumerate(settings, start=1):
        parse_rank_setting(format_ranks(ranks), where=f"setting {number}")
        if ranks in settings[:number - 1]:
            raise MotionTensorError(f"setting {number} ({format_ranks(ranks)}) repeats setting "
                                    f"{settings.index(ranks) + 1}")
    if model is not None:
        check_pairs(model, clips, settings)
    if seed is None:
        seed = secrets.randbelow(2 ** 32)
    if not isinstance(seed, (int, np.integer)) or isinstance(seed, bool) or seed < 0:
        raise MotionTensorError(f"seed must be a whole number >= 0, got {seed!r}")
    rng = np.random.default_rng(int(seed))
    pairs = [(clip, ranks) for clip in clips for ranks in settings]
    order = rng.permutation(len(pairs))
    if blind:
        first = int(rng.integers(2))
        sides = [SIDES[(first + k) % 2] for k in range(len(pairs))]
        sides = [sides[k] for k in rng.permutation(len(pairs))]
    else:
        sides = ["A"] * len(pairs)
    entries = [RatingEntry(pairs[k][0], dict(pairs[k][1]), side) for k, side in zip(order, sides)]
    return RatingSession(str(rater), int(seed), bool(blind), entries)


def key_path(folder: str | os.PathLike) -> Path:
    """The key file of the rater's ``folder``: beside it, ``<folder>.key.json``, not in it."""
    folder = Path(os.path.abspath(os.fspath(folder)))
    return folder.with_name(folder.name + KEY_SUFFIX)
