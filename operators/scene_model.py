"""The motion model packed in the .blend, and the Model panel's state derived from it.

A built model is packed **inside the .blend**: ``scene["motion_tensor_model"]``
holds the bytes of the ``.npz`` file :meth:`MotionModel.save` writes, and
``scene.motion_tensor.model_hash`` their SHA-1.  Python keeps decoded models
in a cache keyed by that hash.  Undo and redo restore the bytes and the hash
together with the sliders, so the cache can never hand a slider a model that
does not belong to the scene state it sees; reopening the file
(``wm.open_mainfile``) decodes the bytes once on first use.  A 2.4 MB model
costs about 1 ms to store or fetch as an ID property.

Ranks and slider weights live in ``scene.motion_tensor`` (see
:mod:`..panels.properties`); the functions here read and write them the way
the operators and the live sliders need.
"""

from __future__ import annotations

import hashlib
import os
import tempfile

import bpy
import numpy as np

#: Scene custom property holding the packed model (the bytes of its .npz file).
MODEL_PROPERTY = "motion_tensor_model"

_models: dict[str, object] = {}
_working: dict[tuple, object] = {}


# --- the model packed in the scene --------------------------------------------------------------

def model_to_bytes(model) -> bytes:
    """The bytes of the ``.npz`` file :meth:`MotionModel.save` writes."""
    with tempfile.TemporaryDirectory(prefix="motion-tensor-") as folder:
        path = os.path.join(folder, "model.npz")
        model.save(path)
        with open(path, "rb") as f:
            return f.read()


def model_from_bytes(data: bytes):
    """Inverse of :func:`model_to_bytes` (raises ModelFileError on foreign or damaged bytes)."""
    from ..motion_tensor.tensor.model import load_model
    with tempfile.TemporaryDirectory(prefix="motion-tensor-") as folder:
        path = os.path.join(folder, "model.npz")
        with open(path, "wb") as f:
            f.write(data)
        return load_model(path)


def _set_model_bytes(scene, data: bytes) -> None:
    # Measured on bpy 4.5: assigning bytes over an existing bytes ID property leaves it empty;
    # removing the old value first stores them whole.
    scene.pop(MODEL_PROPERTY, None)
    scene[MODEL_PROPERTY] = data


def store_model(scene, model) -> str:
    """Pack ``model`` into ``scene`` and cache it; returns its content hash."""
    data = model_to_bytes(model)
    digest = hashlib.sha1(data).hexdigest()
    _set_model_bytes(scene, data)
    scene.motion_tensor.model_hash = digest
    _models[digest] = model
    return digest


def has_model(scene) -> bool:
    return MODEL_PROPERTY in scene and bool(scene.motion_tensor.model_hash)


_STATISTICS = ("tensor_shape", "memory_percent", "e_total")


class ModelSnapshot:
    """The scene's packed model and the UI state derived from it, to restore after a failure."""

    def __init__(self, scene):
        self.scene = scene
        self.data = bytes(scene[MODEL_PROPERTY]) if MODEL_PROPERTY in scene else None
        self.digest = scene.motion_tensor.model_hash
        self.weights = {w.name: w.weight for w in scene.motion_tensor.weights}
        self.ranks = {r.name: (r.rank, r.compare_rank) for r in scene.motion_tensor.mode_ranks}
        self.target = scene.motion_tensor.target
        self.statistics = {name: getattr(scene.motion_tensor, name) for name in _STATISTICS}

    def restore(self) -> None:
        scene, settings = self.scene, self.scene.motion_tensor
        if self.data is None:
            scene.pop(MODEL_PROPERTY, None)
            settings.weights.clear()
            settings.mode_ranks.clear()
        else:
            _set_model_bytes(scene, self.data)
        settings.model_hash = self.digest
        if self.data is not None:
            show_model(scene, scene_model(scene))
            for item in settings.weights:
                item["weight"] = self.weights.get(item.name, item.weight)
            for item in settings.mode_ranks:
                item["rank"], item["compare_rank"] = self.ranks.get(item.name, (item.rank, item.compare_rank))
        for name, value in self.statistics.items():
            setattr(settings, name, value)
        try:
            alive = self.target is None or self.target.name in bpy.data.objects
        except ReferenceError:  # the failed operation replaced it
            alive = False
        settings.target = self.target if alive else None


def scene_model(scene):
    """The full-rank model packed in ``scene`` (decoded once per content hash)."""
    digest = scene.motion_tensor.model_hash
    if digest in _models:
        return _models[digest]
    if MODEL_PROPERTY not in scene:
        raise LookupError(f"scene {scene.name!r} has no motion model: build or load one first")
    data = bytes(scene[MODEL_PROPERTY])
    model = model_from_bytes(data)
    _models[digest or hashlib.sha1(data).hexdigest()] = model
    return model


def scene_ranks(scene, compare: bool = False) -> dict:
    """Mode -> rank from the Model panel (or the Compare panel's ranks)."""
    return {r.name: (r.compare_rank if compare else r.rank) for r in scene.motion_tensor.mode_ranks}


def working_model(scene, ranks: dict | None = None):
    """The scene's model truncated to ``ranks`` (default: the Model panel's), cached."""
    model = scene_model(scene)
    ranks = scene_ranks(scene) if ranks is None else ranks
    full = model.ranks
    wanted = {m: int(r) for m, r in ranks.items() if int(r) != full.get(m)}
    if not wanted:
        return model
    key = (scene.motion_tensor.model_hash, tuple(sorted(wanted.items())))
    if key not in _working:
        if len(_working) > 32:  # ranks change with every slider drag: keep the cache small
            _working.clear()
        _working[key] = model.truncate(wanted)
    return _working[key]


def parse_ranks(text: str) -> dict:
    """``"dof=26 frame=30"`` (spaces or commas) -> ``{"dof": 26, "frame": 30}``."""
    ranks = {}
    for item in text.replace(",", " ").split():
        mode, sep, value = item.partition("=")
        if not sep or not value.strip().isdigit():
            raise ValueError(f"ranks {text!r}: expected mode=rank items such as 'dof=26', got {item!r}")
        ranks[mode.strip()] = int(value)
    return ranks


def format_ranks(ranks: dict) -> str:
    return " ".join(f"{m}={r}" for m, r in ranks.items())


def _model_labels(model) -> dict:
    return {mode: list(values) for mode, values in model.tensor.labels.items()}


def label_value(model, mode: str, text: str):
    """The model's label value (it may be an int) whose text is ``text``."""
    for value in model.tensor.labels[mode]:
        if str(value) == text:
            return value
    raise KeyError(f"{mode} {text!r} is not in the model's labels {model.tensor.labels[mode]}")


# --- model state in the UI: ranks, weights, statistics ----------------------------------------

def show_model(scene, model) -> None:
    """Fill the Model panel's ranks and statistics and one slider per natural-mode entry."""
    settings = scene.motion_tensor
    settings.mode_ranks.clear()
    full = model.full_ranks
    for mode, rank in model.ranks.items():
        item = settings.mode_ranks.add()
        item.name = mode
        item.maximum = int(full[mode])
        # Through the ID properties: filling the panel must not fire a live rewrite per item.
        item["rank"] = item["compare_rank"] = int(rank)
    settings.weights.clear()
    for mode, values in _model_labels(model).items():
        for value in values:
            item = settings.weights.add()
            item.name = f"{mode}:{value}"
            item.mode, item.label = mode, str(value)
            # The mean over a mode's entries is the model's default: a valid, average motion.
            item["weight"] = 1.0 / len(values)
    update_statistics(scene, model)


def update_statistics(scene, model) -> None:
    settings = scene.motion_tensor
    settings.tensor_shape = " x ".join(f"{m} {n}" for m, n in zip(model.tensor.modes, model.tensor.data.shape))
    settings.memory_percent = model.memory_percent()
    settings.e_total = model.e_total()


def weights_of(scene, model=None) -> dict:
    """``{mode: {label: weight}}`` from the sliders, labels as the model spells them."""
    model = model or scene_model(scene)
    weights: dict = {}
    for item in scene.motion_tensor.weights:
        weights.setdefault(item.mode, {})[label_value(model, item.mode, item.label)] = item.weight
    return weights


def set_weights(scene, weights: dict) -> None:
    """Set sliders from ``{mode: {label: weight}}``; entries of a named mode not given get 0."""
    known = {item.mode for item in scene.motion_tensor.weights}
    unknown = set(weights) - known
    if unknown:
        raise KeyError(f"weights name modes {sorted(unknown)}; the model's natural modes are {sorted(known)}")
    given = {mode: {str(k): float(v) for k, v in entries.items()} for mode, entries in weights.items()}
    for mode, entries in given.items():
        labels = {item.label for item in scene.motion_tensor.weights if item.mode == mode}
        if set(entries) - labels:
            raise KeyError(f"{mode} has no entries {sorted(set(entries) - labels)}; it has {sorted(labels)}")
    for item in scene.motion_tensor.weights:
        if item.mode in given:
            # Through the ID property, so that a live target is rewritten once, not per slider.
            item["weight"] = given[item.mode].get(item.label, 0.0)


def weights_name(weights: dict) -> str:
    """A short Action name saying what was blended, mode by mode.

    E.g. ``"Synth bd | grabHighR 50% depositFloorR 50% | repetition mean"``:
    a one-hot mode gives its entry, equal weights give ``"<mode> mean"``,
    modes with a single entry are left out.  The exact weights are stored on
    the Action as JSON (:data:`WEIGHTS_PROPERTY`).
    """
    parts = []
    for mode, entries in weights.items():
        if len(entries) < 2:
            continue
        values = np.array(list(entries.values()), dtype=float)
        chosen = [(label, w) for label, w in entries.items() if abs(w) > 1e-9]
        if np.allclose(values, 1.0 / len(values)):
            parts.append(f"{mode} mean")
        elif len(chosen) == 1 and abs(chosen[0][1] - 1.0) < 1e-9:
            parts.append(str(chosen[0][0]))
        else:
            parts.append(" ".join(f"{label} {100 * w:.0f}%" for label, w in chosen))
    return "Synth " + " | ".join(parts)

