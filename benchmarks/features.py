"""Warping features on every same-class pair of the HDM05 clips (issue 13 §1, §2, §4).

For each motion class, each unordered pair of its clips (clip a warped onto
clip b) is aligned with several feature settings, and the script prints per
setting:

* ``within 1 %``: the share of pairs whose multiscale DTW cost is at most
  1.01x the exact DTW optimum on the same features (how well the multiscale
  method finds the optimum of that cost);
* ``pose deg``: the mean pose distance after warping, E_mot between the
  warped clip and its partner, both root-normalised (how alike the frames
  the warp pairs are; the rotating joints, as everywhere);
* ``path moved``: against the previous default (world-frame features, all
  twelve limbs, unit-scaled 3-vectors), the largest shift of the warping
  path over the pairs, in frames: per partner frame, the mean matched frame.

Settings: ``world full unit`` (the previous default), ``facing full unit``
(the default for classes without a paper preset), ``facing full raw``,
``facing auto raw`` (the class's preset with the paper's cosine of the raw
vectors, ``group_size=None`` or ``"auto"``) and ``facing auto unit`` (the
preset with unit-scaled 3-vectors: the default since issue 24,
``group_size=3``).

Totals over all classes, over the classes that have a paper preset (where the
two differ), and of the default (``group_size=3``).

Then the facing spread after root normalisation (first-frame heading of every
clip of a class, range about their circular mean) with ``heading="travel"``
(the old default) and ``"facing"``.

Run: ``.venv/bin/python benchmarks/features.py`` (reads MOTION_TENSOR_DATA,
default ../shared/mocap).
"""

from __future__ import annotations

import itertools

import numpy as np
from common import data_dir  # this checkout's core on the path

from motion_tensor import load_many
from motion_tensor.physics import motion_features
from motion_tensor.physics.facing import facing_direction, heading_angle
from motion_tensor.physics.features import feature_group_size, feature_preset_for
from motion_tensor.preprocess import normalize_root
from motion_tensor.tensor.metrics import e_mot
from motion_tensor.warping import dtw_path, multiscale_dtw_path, warp_to_reference
from motion_tensor.warping.align import _blocks

SETTINGS = [("world full unit", "world", "full", True), ("facing full unit", "facing", "full", True),
            ("facing full raw", "facing", "full", False), ("facing auto raw", "facing", "auto", False),
            ("facing auto unit", "facing", "auto", True)]
SPREAD_CLASSES = ("jogLeftCircle4StepsRstart", "grabHighR", "hopBothLegs1hops")


def matched_frames(path: np.ndarray, n_reference: int) -> np.ndarray:
    """Per reference frame, the mean motion frame the path pairs with it."""
    return np.bincount(path[:, 1], weights=path[:, 0], minlength=n_reference) \
        / np.bincount(path[:, 1], minlength=n_reference)


def features_of(clips, frame: str, preset: str, unit: bool) -> list[np.ndarray]:
    arrays = [motion_features(c, preset, frame=frame) for c in clips]
    return [_blocks(a, 3, c.name, unit) for a, c in zip(arrays, clips)]


def summary(total: dict) -> str:
    return f"{np.mean(total['within']):>8.1%} {np.mean(total['pose']):>8.2f} {total['moved']:>6.0f}"


def spread(clips, heading: str) -> float:
    """Range in degrees of the clips' first-frame facing after ``normalize_root``."""
    angles = np.array([heading_angle(facing_direction(normalize_root(c, heading=heading)),
                                     c.skeleton.up_axis) for c in clips])
    centre = np.angle(np.exp(1j * angles).mean())
    offsets = np.degrees(np.angle(np.exp(1j * (angles - centre))))
    return float(offsets.max() - offsets.min())


def main() -> None:
    root = data_dir() / "hdm05" / "cut_amc"
    classes = sorted(d.name for d in root.iterdir() if d.is_dir() and d.name != "asf")
    totals = {name: {"within": [], "pose": [], "moved": 0.0} for name, *_ in SETTINGS}
    paper = {name: {"within": [], "pose": [], "moved": 0.0} for name, *_ in SETTINGS}
    default = {"within": [], "pose": [], "moved": 0.0}
    print(f"{'class':<28} {'preset':<10} {'pairs':>5}  " + "  ".join(
        f"{name:>24}" for name, *_ in SETTINGS))
    print(f"{'':<28} {'':<10} {'':>5}  " + "  ".join(
        f"{'within1% pose deg moved':>24}" for _ in SETTINGS))
    spreads = []
    for motion_class in classes:
        clips = load_many(root / motion_class)
        normalised = [normalize_root(c) for c in clips]
        preset = feature_preset_for(clips)
        if motion_class in SPREAD_CLASSES:
            spreads.append((motion_class, spread(clips, "travel"), spread(clips, "facing")))
        pairs = list(itertools.combinations(range(len(clips)), 2))
        row, baseline = [], {}
        for name, frame, spec, unit in SETTINGS:
            arrays = features_of(clips, frame, preset if spec == "auto" else spec, unit)
            within, pose, moved = [], [], 0.0
            for a, b in pairs:
                path, cost = multiscale_dtw_path(arrays[a], arrays[b], fps=clips[a].fps)
                exact = dtw_path(arrays[a], arrays[b])[1]
                within.append(cost <= 1.01 * exact)
                warped = warp_to_reference(normalised[a], path, clips[b].n_frames)
                pose.append(e_mot(normalised[b], warped))
                frames = matched_frames(path, clips[b].n_frames)
                if name == SETTINGS[0][0]:
                    baseline[a, b] = frames
                moved = max(moved, float(np.abs(frames - baseline[a, b]).max()))
            chosen = [totals[name]]
            if feature_group_size(preset) is None:
                chosen.append(paper[name])
            if name == "facing auto unit":
                chosen.append(default)
            for total in chosen:
                total["within"] += within
                total["pose"] += pose
                total["moved"] = max(total["moved"], moved)
            row.append(summary({"within": within, "pose": pose, "moved": moved}))
        print(f"{motion_class:<28} {preset:<10} {len(pairs):>5}  " + "  ".join(f"{r:>24}" for r in row),
              flush=True)
    for label, subtotal in (("all classes", totals), ("classes of paper presets", paper)):
        print(f"{label:<28} {'':<10} {len(subtotal[SETTINGS[0][0]]['within']):>5}  " + "  ".join(
            f"{summary(t):>24}" for t in subtotal.values()))
    print(f"{'all classes, the default':<28} {'':<10} {len(default['within']):>5}  "
          f"{summary(default):>24}   (group_size=3: every preset unit-scaled)")
    print()
    print("first-frame facing after normalize_root, range over the class's clips (degrees)")
    for motion_class, travel, facing in spreads:
        print(f"  {motion_class:<28} heading='travel' {travel:7.2f}   heading='facing' {facing:7.2f}")


if __name__ == "__main__":
    main()
