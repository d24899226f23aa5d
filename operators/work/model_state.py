"""The Model panel's state filled from a model: its ranks, one slider per natural-mode entry, its statistics."""

from __future__ import annotations


def show_model(scene, model) -> None:
    """Fill the Model panel's ranks and statistics and one slider per natural-mode entry.

    Sliders start at the mean of their mode, or keep their weights when the
    mode has the same entries as before and not all of them are 0 (a rebuild
    keeps the user's blend).
    """
    settings = scene.motion_tensor
    previous: dict[str, dict[str, float]] = {}
    for item in settings.weights:
        previous.setdefault(item.mode, {})[item.label] = item.weight
    settings.mode_ranks.clear()
    full = model.full_ranks
    for mode, rank in model.ranks.items():
        item = settings.mode_ranks.add()
        item.name = mode
        item.maximum = int(full[mode])
        # Through the ID properties: filling the panel must not fire a live rewrite per item.
        item["rank"] = item["compare_rank"] = int(rank)
    settings.weights.clear()
    for mode, values in model.tensor.labels.items():
        kept = previous.get(mode) if set(previous.get(mode, ())) == {str(v) for v in values} else None
        if kept and not any(kept.values()):  # all 0 gives no motion: start from the mean again
            kept = None
        for value in values:
            item = settings.weights.add()
            item.name = f"{mode}:{value}"
            item.mode, item.label = mode, str(value)
            # The mean over a mode's entries is the model's default: a valid, average motion.
            item["weight"] = kept[str(value)] if kept else 1.0 / len(values)
    update_statistics(scene, model)


def update_statistics(scene, model) -> None:
    settings = scene.motion_tensor
    settings.tensor_shape = " x ".join(f"{m} {n}" for m, n in zip(model.tensor.modes, model.tensor.data.shape))
    settings.memory_percent = model.memory_percent()
    settings.e_total = model.e_total()
