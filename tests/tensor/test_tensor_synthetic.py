"""The procedural clip set used for known-ground-truth tests and the data-free demo."""

import numpy as np
import pytest

from motion_tensor.errors import MotionTensorError
from motion_tensor.synthetic import STYLES, hdm05_like_skeleton, synthetic_motions
from motion_tensor.tensor.metrics import e_mot


def test_skeleton_has_the_hdm05_layout():
    skeleton = hdm05_like_skeleton()
    assert skeleton.n_joints == 31 and skeleton.names[:3] == ("root", "lhipjoint", "lfemur")
    assert sum(len(skeleton.rotation_channels(j)) for j in range(31)) == 59  # + 3 root translations
    assert len(skeleton.rotating_joints()) == 29
    assert skeleton.metadata["synthetic"] and skeleton.metadata["format"] == "asf"
    height = np.ptp(skeleton.rest_positions()[:, 1])
    assert 1.3 < height < 1.8
    tall = hdm05_like_skeleton(1.1)
    assert np.allclose(tall.offsets, 1.1 * skeleton.offsets)


def test_clip_grid_labels_and_synthetic_marking():
    motions = synthetic_motions(n_actors=2, n_styles=3, n_repetitions=2, n_frames=30)
    assert len(motions) == 12
    assert {(m.labels["actor"], m.labels["style"], m.labels["repetition"]) for m in motions} == {
        (f"A{a}", s, r) for a in (1, 2) for s in list(STYLES)[:3] for r in (1, 2)}
    for m in motions:
        assert m.metadata["synthetic"] and m.name.startswith("SYN_") and m.n_frames == 30
        assert np.allclose(np.linalg.norm(m.rotations, axis=-1), 1.0)
        feet = m.positions()[0, [m.skeleton.index("ltoes"), m.skeleton.index("rtoes")], 1]
        assert np.all(np.abs(feet) < 0.12)  # standing on the floor at the start


def test_variations_are_small_within_a_style_and_large_between_styles():
    motions = {(m.labels["style"], m.labels["repetition"]): m
               for m in synthetic_motions(n_actors=1, n_styles=2, n_repetitions=2)}
    takes = e_mot(motions[("grab", 1)], motions[("grab", 2)])
    styles = e_mot(motions[("grab", 1)], motions[("deposit", 1)])
    assert 0 < takes < styles / 3


def test_reproducible_and_timing_varies_on_request():
    a = synthetic_motions(n_actors=2, n_styles=1, n_repetitions=1, seed=4)
    b = synthetic_motions(n_actors=2, n_styles=1, n_repetitions=1, seed=4)
    assert all(np.array_equal(x.rotations, y.rotations) for x, y in zip(a, b))
    varied = synthetic_motions(n_actors=4, n_styles=1, n_repetitions=1, vary_timing=True)
    assert len({m.n_frames for m in varied}) > 1
    with pytest.raises(MotionTensorError, match="styles"):
        synthetic_motions(n_styles=9)
