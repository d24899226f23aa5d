"""Natural-mode labels from the file names of the HDM05 and CMU databases.

HDM05 "cut" clips are named ``HDM_<actor>_<class>_<take>_<fps>`` (Müller et
al., "Documentation Mocap Database HDM05", Tech. Report CG-2007-2, Universität
Bonn, 2007), e.g. ``HDM_bd_squat1Reps_001_120``: actor ``bd``, motion class
``squat1Reps`` (the *style* mode of the tensor), take 1, 120 Hz.  CMU clips are
named ``<subject>_<trial>`` (``02_01``); their names carry no motion class.

The tensor's *repetition* mode needs the rank of a take among the clips of
the same actor and class that are loaded together (HDM05 take numbers run on
across actors: bk's depositFloorR takes are 007-009), so
:func:`clip_labels` ranks takes within a set of names.

Examples
--------
>>> parse_clip_name("HDM_bd_squat1Reps_003_120")
{'dataset': 'HDM05', 'actor': 'bd', 'style': 'squat1Reps', 'take': 3, 'fps': 120.0}
>>> [labels["repetition"] for labels in clip_labels(["HDM_bk_grabHighR_009_120",
...                                                  "HDM_bk_grabHighR_007_120"])]
[2, 1]
"""

from __future__ import annotations

import re
from collections.abc import Iterable

__all__ = ["parse_clip_name", "clip_labels", "action_labels", "label_from_text", "fps_from_name",
           "asf_candidates"]

_HDM05 = re.compile(r"HDM_(?P<actor>[^_]+)_(?P<style>.+)_(?P<take>\d+)_(?P<fps>\d+)\Z")
_CMU = re.compile(r"(?P<actor>\d+)_(?P<take>\d+)\Z")
# Blender names a copy "Walk.001"; its FBX importer names Actions "<object>|<take>[|<layer>]".
_DUPLICATE = re.compile(r"\.\d{3}\Z")
_CLIP_EXTENSION = re.compile(r"\.(bvh|amc|fbx)\Z", re.IGNORECASE)


def parse_clip_name(stem: str) -> dict:
    """Labels a clip's file stem states.

    Returns
    -------
    dict
        For HDM05 names ``dataset="HDM05"``, ``actor``, ``style`` (the motion
        class), ``take`` (int) and ``fps``; for CMU names ``dataset="CMU"``,
        ``actor`` (the subject, as written), ``style=None`` and ``take`` (the
        trial, int); otherwise an empty dict.
    """
    match = _HDM05.match(stem)
    if match:
        return {"dataset": "HDM05", "actor": match["actor"], "style": match["style"],
                "take": int(match["take"]), "fps": float(match["fps"])}
    match = _CMU.match(stem)
    if match:
        return {"dataset": "CMU", "actor": match["actor"], "style": None,
                "take": int(match["take"])}
    return {}


def label_from_text(text: str, known: Iterable = ()):
    """The natural-mode label a text stands for (typed in a panel, stored on a clip).

    The one of ``known`` (e.g. a model's labels of that mode) whose text it is,
    else a whole number (a repetition) as an ``int``, else the text itself;
    spaces around it do not count.

    Examples
    --------
    >>> label_from_text(" 2 "), label_from_text("bd"), label_from_text("02", known=["01", "02"])
    (2, 'bd', '02')
    """
    text = str(text).strip()
    for value in known:
        if str(value) == text:
            return value
    return int(text) if text.isascii() and text.isdigit() else text


def fps_from_name(stem: str) -> float | None:
    """The frame rate an HDM05 name ends with (``..._120``), else ``None``."""
    return parse_clip_name(stem).get("fps")


def asf_candidates(stem: str) -> list[str]:
    """File names of the skeleton a clip called ``stem`` belongs to, by database convention."""
    labels = parse_clip_name(stem)
    if labels.get("dataset") == "HDM05":
        return [f"HDM_{labels['actor']}.asf"]
    if labels.get("dataset") == "CMU":
        return [f"{labels['actor']}.asf"]
    return []


def clip_labels(stems: Iterable[str]) -> list[dict]:
    """Labels for a set of clips, with ``repetition`` ranked within the set.

    Parameters
    ----------
    stems : iterable of str
        File stems of the clips loaded together.

    Returns
    -------
    list of dict
        Per stem, :func:`parse_clip_name`'s ``dataset``, ``actor``, ``style``
        and ``take`` plus ``repetition``: the 1-based rank of the take among
        the given clips of the same dataset, actor and style (ties broken by
        name).  Names that follow neither convention get an empty dict.
    """
    stems = list(stems)
    labels = [{k: v for k, v in parse_clip_name(s).items() if k != "fps"} for s in stems]
    groups: dict[tuple, list[int]] = {}
    for index, entry in enumerate(labels):
        if entry:
            groups.setdefault((entry["dataset"], entry["actor"], entry["style"]), []).append(index)
    for members in groups.values():
        members.sort(key=lambda i: (labels[i]["take"], stems[i]))
        for rank, index in enumerate(members, start=1):
            labels[index]["repetition"] = rank
    return labels


def _patterned_stem(name: str) -> str | None:
    """The part of an Action or file name that follows the HDM05 or CMU pattern, if one does: the
    whole name or one ``|``-separated part (the last first), without Blender's duplicate suffix
    (``.001``) or a clip file's extension."""
    for part in [name, *reversed(name.split("|"))]:
        stem = _CLIP_EXTENSION.sub("", _DUPLICATE.sub("", part.strip()))
        if parse_clip_name(stem):
            return stem
    return None


def action_labels(names: Iterable[str], known: Iterable[str] = ()) -> list[dict]:
    """Labels for clips named after Blender Actions (or files), repetitions ranked with ``known``.

    Parameters
    ----------
    names : iterable of str
        The new clips' names: an Action's (``HDM_bd_grabHighR_001_120`` from
        Blender's BVH importer, ``Armature|HDM_bd_grabHighR_001_120`` from its
        FBX importer, ``02_01.001`` for a copy) or a file's.
    known : iterable of str
        Names of the clips already in the set, which the new takes rank after.

    Returns
    -------
    list of dict
        Per name that follows the HDM05 or CMU pattern (see
        :func:`_patterned_stem`), :func:`clip_labels`' labels, ``repetition``
        ranked among ``known`` and ``names``; per other name ``{"style": name}``
        without the duplicate suffix, the actor and repetition left to the user.

    Examples
    --------
    >>> action_labels(["Armature|HDM_bd_grabHighR_002_120", "Walk.001"], known=["HDM_bd_grabHighR_001_120"])
    [{'dataset': 'HDM05', 'actor': 'bd', 'style': 'grabHighR', 'take': 2, 'repetition': 2}, {'style': 'Walk'}]
    """
    names, known = list(names), list(known)
    stems = [_patterned_stem(name) or "" for name in known + names]
    labels = clip_labels(stems)[len(known):]
    return [entry if entry else {"style": _DUPLICATE.sub("", name.strip())}
            for name, entry in zip(names, labels)]
