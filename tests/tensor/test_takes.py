"""The takes a tensor is built from (issue 23 #5): the core's default is Blender Build's 'Common'."""

import numpy as np
import pytest

import motion_tensor as mt
from motion_tensor.errors import MissingCellsError, MotionTensorError
from motion_tensor.synthetic import synthetic_motions


def labels(*cells):
    return [{"actor": a, "style": s, "repetition": r} for a, s, r in cells]


def test_the_first_common_takes_of_every_actor_and_style_are_kept():
    clips = labels(("bd", "grab", "3"), ("bd", "grab", "1"), ("bd", "grab", "2"), ("bk", "grab", "10"),
                   ("bk", "grab", "2"), ("bd", "deposit", "1"), ("bd", "deposit", "2"), ("bk", "deposit", "1"),
                   ("bk", "deposit", "2"), ("bk", "deposit", "3"))
    selection = mt.choose_takes(clips)
    # in repetition order, numbers as numbers ("10" after "2"), whatever the clips' order
    assert selection.kept == (1, 2, 3, 4, 5, 6, 7, 8) and selection.unused == (0, 9)
    assert selection.per_group == 2 and selection.counts == (2, 3)
    assert selection.summary() == "kept 2 of 2–3 takes per actor and style (common); 2 clips unused"
    assert mt.choose_takes(clips, takes="all").kept == tuple(range(10))
    assert mt.choose_takes(clips, takes="all").summary() == ""
    assert mt.choose_takes(clips, modes=("actor", "style")).unused == ()  # no take mode: every clip
    one_style = mt.choose_takes(clips[:5])
    assert one_style.summary() == "kept 2 of 2–3 takes per actor (common); 1 clips unused"


def test_bad_choices_are_refused():
    with pytest.raises(MotionTensorError, match=r"takes must be one of \('common', 'all'\)"):
        mt.choose_takes(labels(("bd", "grab", 1)), takes="strict")
    with pytest.raises(MotionTensorError, match="clips 1 lack labels"):
        mt.choose_takes(labels(("bd", "grab", 1)) + [{"actor": "bk"}])


@pytest.fixture(scope="module")
def uneven():
    """3 actors x 2 styles x 3 takes, A2 without its third deposit take and A3 without its third grab."""
    motions = synthetic_motions(n_actors=3, n_styles=2, n_repetitions=3, n_frames=30)
    return [m for m in motions if (m.labels["actor"], m.labels["style"], m.labels["repetition"])
            not in {("A2", "deposit", 3), ("A3", "grab", 3)}]


def test_build_tensor_keeps_the_common_takes_and_names_the_unused_clips(uneven):
    tensor = mt.build_tensor(uneven, align=None)
    assert tensor.labels["repetition"] == [1, 2] and tensor.observed.all()
    unused = [m.name for m in uneven if m.labels["repetition"] == 3]
    assert tensor.reference["unused"] == unused and len(unused) == 4
    assert tensor.reference["takes"] == "kept 2 of 2–3 takes per actor and style (common); 4 clips unused"
    chosen = mt.build_tensor([m for m in uneven if m.labels["repetition"] < 3], align=None, takes="all")
    np.testing.assert_array_equal(tensor.data, chosen.data)
    assert "unused" not in chosen.reference
    with pytest.raises(MissingCellsError, match="2 of 18 grid cells"):
        mt.build_tensor(uneven, align=None, takes="all")
    model = mt.MotionModel(tensor)  # the report survives a model file
    assert mt.load_model(_saved(model)).tensor.reference["unused"] == unused


def _saved(model):
    import io
    buffer = io.BytesIO()
    model.save(buffer)
    buffer.seek(0)
    return buffer


def test_a_style_an_actor_never_recorded_is_still_a_missing_cell(uneven):
    without = [m for m in uneven if (m.labels["actor"], m.labels["style"]) != ("A1", "grab")]
    with pytest.raises(MissingCellsError, match=r"2 of 12 grid cells have no motion: \[\{'actor': 'A1', "
                                                r"'style': 'grab', 'repetition': 1\}"):
        mt.build_tensor(without, align=None)
    assert mt.build_tensor(without, align=None, fill="impute").observed.sum() == 10


def test_a_reference_among_the_unused_takes_is_refused_by_name(uneven):
    third = next(m for m in uneven if m.labels["repetition"] == 3)
    with pytest.raises(MotionTensorError, match=rf"reference clip '{third.name}' is among the takes left "
                                                r"unused \(kept 2 of 2–3 .*pass takes='all'"):
        mt.build_tensor(uneven, align=None, reference=third.name)
