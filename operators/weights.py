"""The synthesis panel's weights: ``{mode: {label: weight}}`` from and to the sliders, checked and named,
and the model's label a slider's (or a clip's) text names.

Pure Python over the scene state (no core import), so that the panels read it while they draw.
"""

from __future__ import annotations

import json
import math

from .packed_model import scene_model


def label_value(model, mode: str, text: str):
    """The model's label value (it may be an int) whose text is ``text``."""
    for value in model.tensor.labels[mode]:
        if str(value) == text:
            return value
    raise LookupError(f"{mode} {text!r} is not in the model's labels {list(model.tensor.labels[mode])}")


def weights_of(scene, model=None) -> dict:
    """``{mode: {label: weight}}`` from the sliders, labels as the model spells them."""
    model = model or scene_model(scene)
    by_text = {mode: {str(value): value for value in values} for mode, values in model.tensor.labels.items()}
    weights: dict = {}
    for item in scene.motion_tensor.weights:
        label = by_text.get(item.mode, {}).get(item.label)
        if label is None:
            label = label_value(model, item.mode, item.label)  # refused: the labels named in the error
        weights.setdefault(item.mode, {})[label] = item.weight
    return weights


def _weight(mode: str, label, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"weights: {mode} {label} must be a finite number, got {json.dumps(value)[:40]}")
    return float(value)


def parse_weights(scene, text: str) -> dict:
    """``{mode: {label: weight}}`` from the Synthesize operator's JSON, checked against the sliders.

    Per mode either ``{label: weight}`` (entries not given get 0) or a list
    with one weight per entry, in the sliders' order (as the core accepts).
    """
    try:
        given = json.loads(text)
    except ValueError as error:
        raise ValueError(f"weights are not valid JSON ({error}); expected e.g. "
                         '{"style": {"grabHighR": 0.5, "depositFloorR": 0.5}}') from None
    if not isinstance(given, dict):
        raise ValueError("weights: expected a JSON object of modes, e.g. {\"style\": [0.5, 0.5]}")
    labels: dict[str, list[str]] = {}
    for item in scene.motion_tensor.weights:
        labels.setdefault(item.mode, []).append(item.label)
    unknown = sorted(set(given) - set(labels))
    if unknown:
        raise LookupError(f"weights name modes {unknown}; the model's natural modes are {sorted(labels)}")
    weights = {}
    for mode, entries in given.items():
        if isinstance(entries, list) and len(entries) == len(labels[mode]):
            entries = dict(zip(labels[mode], entries))
        if not isinstance(entries, dict):
            raise ValueError(f"weights for {mode}: expected {{label: weight}} or a list of "
                             f"{len(labels[mode])} weights ({', '.join(labels[mode])}), "
                             f"got {json.dumps(entries)[:40]}")
        extra = sorted(set(map(str, entries)) - set(labels[mode]))
        if extra:
            raise LookupError(f"{mode} has no entries {extra}; it has {labels[mode]}")
        weights[mode] = {str(label): _weight(mode, label, value) for label, value in entries.items()}
    return weights


def set_weights(scene, weights: dict) -> None:
    """Set sliders from ``{mode: {label: weight}}`` (:func:`parse_weights`); entries not given get 0."""
    for item in scene.motion_tensor.weights:
        if item.mode in weights:
            # Through the ID property, so that a live target is rewritten once, not per slider.
            item["weight"] = weights[item.mode].get(item.label, 0.0)


def zero_modes(weights: dict) -> list[str]:
    """Modes whose weights are all 0: their synthesis would be the zero vector, i.e. the rest pose."""
    return [mode for mode, entries in weights.items() if entries and all(abs(w) < 1e-12 for w in entries.values())]


def outside_hull(weights: dict) -> list[str]:
    """Modes whose weights are not a convex combination of their labels (extrapolation)."""
    return [mode for mode, entries in weights.items()
            if entries and (min(entries.values()) < -1e-9 or abs(sum(entries.values()) - 1.0) > 1e-6)]


def weights_name(weights: dict) -> str:
    """A short Action name saying what was blended, mode by mode.

    E.g. ``"Synth bd | grabHighR 50% depositFloorR 50% | repetition mean"``:
    a one-hot mode gives its entry, equal weights give ``"<mode> mean"``,
    modes with a single entry are left out.  The exact weights are stored on
    the Action as JSON (:data:`.names.WEIGHTS_PROPERTY`).
    """
    parts = []
    for mode, entries in weights.items():
        if len(entries) < 2:
            continue
        mean = 1.0 / len(entries)
        chosen = [(label, w) for label, w in entries.items() if abs(w) > 1e-9]
        if all(abs(w - mean) <= 1e-8 + 1e-5 * mean for w in entries.values()):  # numpy's allclose
            parts.append(f"{mode} mean")
        elif len(chosen) == 1 and abs(chosen[0][1] - 1.0) < 1e-9:
            parts.append(str(chosen[0][0]))
        else:
            parts.append(" ".join(f"{label} {100 * w:.0f}%" for label, w in chosen))
    return "Synth " + " | ".join(parts)
