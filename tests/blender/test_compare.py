"""Compare and render as a new user meets them (issue 17 #10, #11, #14); video comparisons, captions
and clearing a comparison (issue 15 §1, §3)."""

import os

import bpy
import numpy as np
import pytest

from rendered import figure, read_png, video_frame


@pytest.fixture
def compared(scene):
    assert bpy.ops.motion_tensor.compare(clip_index=0, ranks="dof=8") == {'FINISHED'}
    return scene


@pytest.fixture
def unsaved_compared(scene, tmp_path):
    """The model loaded into a new, never saved file, with a comparison shown."""
    model = tmp_path / "model.npz"
    assert bpy.ops.motion_tensor.save_model(filepath=str(model)) == {'FINISHED'}
    clips = [(c.source_path, c.repetition) for c in scene.motion_tensor.clips]
    bpy.ops.wm.read_homefile(use_empty=True)
    assert bpy.ops.motion_tensor.load_model(filepath=str(model)) == {'FINISHED'}
    path, repetition = clips[0]
    assert bpy.ops.motion_tensor.import_clips(filepath=path) == {'FINISHED'}
    bpy.context.scene.motion_tensor.clips[0].repetition = repetition
    assert bpy.ops.motion_tensor.compare(clip_index=0, ranks="dof=8") == {'FINISHED'}
    assert not bpy.data.filepath
    return bpy.context.scene


def test_render_refuses_an_empty_path_and_a_blend_relative_path_in_an_unsaved_file(unsaved_compared,
                                                                                    tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for filepath, message in (("", "no file given"), ("  ", "no file given"),
                              ("//comparison.png", r"'//comparison.png' is relative to the \.blend file, "
                                                   r"which is not saved yet")):
        with pytest.raises(RuntimeError, match=message):
            bpy.ops.motion_tensor.render_comparison(filepath=filepath, resolution=64)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["model.npz"]  # nothing hidden written


def test_render_resolves_blend_relative_paths_and_reports_the_absolute_path(compared, tmp_path,
                                                                            monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    blend = tmp_path / "saved" / "rating.blend"
    blend.parent.mkdir()
    assert bpy.ops.wm.save_as_mainfile(filepath=str(blend)) == {'FINISHED'}
    capsys.readouterr()
    assert bpy.ops.motion_tensor.render_comparison(filepath="//shots/panels", frames="5",
                                                   resolution=64) == {'FINISHED'}
    written = blend.parent / "shots" / "panels.png"
    assert written.stat().st_size > 100
    assert f"Wrote {written}:" in capsys.readouterr().out
    assert [p.name for p in tmp_path.iterdir()] == ["saved"]  # nothing in the working directory


@pytest.mark.parametrize("frames", ["500", "-5", "1 77"])
def test_render_refuses_frames_outside_the_compared_clip(compared, tmp_path, frames):
    original = next(o for o in compared.objects if o.get("motion_tensor_role") == "original")
    n_frames = int(original.animation_data.action.frame_range[1])
    with pytest.raises(RuntimeError, match=rf"outside the compared clip's frames 1-{n_frames}"):
        bpy.ops.motion_tensor.render_comparison(filepath=str(tmp_path / "x.png"),
                                                frames=frames.replace("77", str(n_frames + 1)))
    assert not (tmp_path / "x.png").exists()


def test_an_overlaid_comparison_renders_overlaid(compared, tmp_path):
    path = tmp_path / "overlay.png"
    compared.motion_tensor.compare_display = 'OVERLAY'
    assert bpy.ops.motion_tensor.compare(clip_index=0, ranks="dof=8") == {'FINISHED'}
    assert bpy.ops.motion_tensor.render_comparison(filepath=str(path), frames="20", resolution=96) == {'FINISHED'}
    image = read_png(path)
    assert image.shape == (96, 2 * 96, 3)  # original with reconstruction | synthesis
    overlaid, synthesis = (figure(p) for p in (image[:, :96], image[:, 96:]))
    assert overlaid.mean() > 0.01 and synthesis.mean() > 0.01
    colours = image[:, :96][overlaid]
    assert (colours[:, 2] > colours[:, 0] + 0.1).any() and (colours[:, 0] > colours[:, 2] + 0.1).any()


@pytest.mark.parametrize("ranks, expected", [
    ("frame = 3", "frame=3"), ("frame=3, dof=8", "frame=3 dof=8"), ("dof =8 ,frame= 3", "frame=3 dof=8")])
def test_ranks_are_read_leniently(scene, ranks, expected):
    assert bpy.ops.motion_tensor.compare(clip_index=0, ranks=ranks) == {'FINISHED'}
    shown = dict(item.split("=") for item in scene.motion_tensor.compare_ranks.split())
    assert all(shown[mode] == rank for mode, rank in (i.split("=") for i in expected.split()))


@pytest.mark.parametrize("ranks, message", [
    ("frame=-3", r"ranks: rank frame=-3 is out of range: frame takes 1 to \d+"),
    ("dof=500", r"ranks: rank dof=500 is out of range: dof takes 1 to 119"),
    ("frame=3 frame=4", r"ranks 'frame=3 frame=4' gives frame twice"),
    ("dof=many", r"ranks: rank of dof must be a whole number, got 'many'"),
    ("dof 8", r"ranks 'dof 8': expected mode=rank items"),
    ("legs=3", r"ranks names mode 'legs'; the model's modes are frame, dof, actor, style, repetition"),
    ("frame=" + "9" * 400, r"ranks: rank frame=9{17}\.\.\. is out of range"),
])
def test_bad_ranks_name_the_mode_and_the_allowed_range(scene, ranks, message):
    with pytest.raises(RuntimeError, match="Cannot compare: " + message) as refused:
        bpy.ops.motion_tensor.compare(clip_index=0, ranks=ranks)
    assert len(str(refused.value)) < 200


_videos = {}


@pytest.fixture
def video(registered, built_blend, tmp_path_factory):
    """A 64-frame clip compared at reduced ranks (the model rebuilt at 64 frames), rendered as .mp4
    once per test session."""
    if "path" in _videos:
        return _videos["path"]
    bpy.ops.wm.open_mainfile(filepath=str(built_blend))
    settings = bpy.context.scene.motion_tensor
    settings.n_frames = 64
    assert bpy.ops.motion_tensor.build_model() == {'FINISHED'}
    assert bpy.ops.motion_tensor.compare(clip_index=0, ranks="frame=8 dof=8") == {'FINISHED'}
    path = tmp_path_factory.mktemp("video") / "comparison.mp4"
    counts = _data_counts()
    assert bpy.ops.motion_tensor.render_comparison(filepath=str(path), resolution=256) == {'FINISHED'}
    assert _data_counts() == counts  # the render's scene, camera, ground and captions are gone again
    _videos["path"] = path
    return path


def _data_counts():
    return {kind: len(getattr(bpy.data, kind)) for kind in
            ("objects", "meshes", "materials", "curves", "cameras", "scenes", "worlds")}


def test_a_64_frame_comparison_renders_as_h264_video_of_the_whole_clip(video):
    clip = bpy.data.movieclips.load(str(video))
    try:
        assert clip.frame_duration == 64
        assert clip.size[0] >= 2 * clip.size[1] and clip.size[1] == 256
    finally:
        bpy.data.movieclips.remove(clip)
    assert [p.name for p in video.parent.iterdir()] == ["comparison.mp4"]  # no scratch folder left


def test_the_video_shows_both_figures_in_the_frame_with_captions_and_a_moving_pose(video, tmp_path):
    first, middle = video_frame(video, 1, tmp_path), video_frame(video, 32, tmp_path)
    height, width = first.shape[:2]
    for picture in (first, middle):
        sky = picture[:height // 32]  # the top rows: background only, nobody cut off there
        assert np.abs(sky - sky.reshape(-1, 3).mean(axis=0)).max() < 0.15
        upper = picture[:2 * height // 3]
        left, right = figure(upper[:, :width // 2]), figure(upper[:, width // 2:])
        assert left.mean() > 0.005 and right.mean() > 0.005
        dark = np.all(picture[-height // 3:] < 0.3, axis=-1)  # caption letters in the bottom third
        assert dark[:, :width // 2].any() and dark[:, width // 2:].any()
    assert np.abs(first - middle).max() > 0.2  # the figures move


def _caption_ink(picture):
    """Columns of the caption band (the bottom third, below the figures) with letters in them."""
    band = picture[2 * picture.shape[0] // 3:].mean(axis=-1)
    return (band < np.median(band) - 0.12).any(axis=0)  # darker than the ground, antialiased letters too


def test_captions_side_by_side_keep_apart_at_a_small_height(compared, tmp_path):
    # figures close for their size, as a clip that walks far has them (the picture frames the whole walk)
    compared.motion_tensor.compare_offset = 0.8
    assert bpy.ops.motion_tensor.compare(clip_index=0, ranks="frame=12 dof=16") == {'FINISHED'}
    folder = tmp_path / "frames"
    assert bpy.ops.motion_tensor.render_comparison(filepath=str(folder) + os.sep, resolution=240) == {'FINISHED'}
    picture = read_png(folder / "frame_0001.png")[::-1]
    columns = np.flatnonzero(figure(picture[:picture.shape[0] // 2]).any(axis=0))  # figures against the sky
    split = columns[np.argmax(np.diff(columns))]
    left, right = int(columns[columns <= split].mean()), int(columns[columns > split].mean())
    ink = _caption_ink(picture)
    runs = np.diff(np.flatnonzero(np.r_[True, ink[left:right], True])) - 1  # ink-free runs between the figures
    print(f"figures at columns {left} and {right}: captions {runs.max()} px apart at most")
    # apart by more than the 2 px between letters (overlapping, the old captions left none wider)
    assert runs.max() >= 6
    assert ink[left - 5:left + 5].any() and ink[right - 5:right + 5].any()  # both still drawn


def test_a_folder_gets_a_png_sequence_of_the_whole_clip(compared, tmp_path):
    folder = tmp_path / "frames"
    assert bpy.ops.motion_tensor.render_comparison(filepath=str(folder) + os.sep, resolution=64) == {'FINISHED'}
    n_frames = compared.frame_end - compared.frame_start + 1
    names = sorted(p.name for p in folder.iterdir())
    assert len(names) == n_frames and names[0] == "frame_0001.png"
    assert read_png(folder / names[0]).shape == (64, 128, 3)


@pytest.mark.parametrize("where", ["under a file", "in /proc"])
def test_an_unwritable_output_path_is_one_clear_report_and_nothing_written(compared, tmp_path, where):
    blocker = tmp_path / "notes.txt"
    blocker.write_text("a file, not a folder")
    target = blocker / "x.mp4" if where == "under a file" else "/proc/motion-tensor.mp4"
    counts = _data_counts()
    with pytest.raises(RuntimeError, match="Cannot render the comparison: ") as refused:
        bpy.ops.motion_tensor.render_comparison(filepath=str(target), resolution=64)
    assert str(os.path.dirname(target)) in str(refused.value) and "Errno" not in str(refused.value)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt"] and _data_counts() == counts


def test_captions_name_the_clip_ranks_memory_and_e_mot_and_toggle(compared):
    settings = compared.motion_tensor
    captions = {o["motion_tensor_caption"]: o for o in compared.objects if o.get("motion_tensor_caption")}
    assert set(captions) == {"original", "reconstruction"}
    text = captions["reconstruction"].data.body
    assert captions["original"].data.body == f"{settings.compare_clip}\noriginal"
    assert text.splitlines() == ["dof=8", f"{settings.compare_memory_percent:.1f} % memory",
                                 f"E_mot {settings.compare_e_mot:.2f}°"]
    settings.compare_captions = False
    assert all(o.hide_viewport and o.hide_render for o in captions.values())
    settings.compare_captions = True
    assert not any(o.hide_viewport for o in captions.values())


def test_clearing_the_comparison_removes_everything_compare_made(scene):
    before = _data_counts(), len(bpy.data.actions), len(bpy.data.armatures)
    assert bpy.ops.motion_tensor.compare(clip_index=0, ranks="dof=8") == {'FINISHED'}
    assert bpy.ops.motion_tensor.clear_comparison() == {'FINISHED'}
    assert (_data_counts(), len(bpy.data.actions), len(bpy.data.armatures)) == before
    assert not scene.motion_tensor.compare_ranks


def test_an_overlaid_video_shows_the_reconstruction_as_a_ghost_over_the_original(compared, tmp_path):
    compared.motion_tensor.compare_display = 'OVERLAY'
    assert bpy.ops.motion_tensor.compare(clip_index=0, ranks="dof=8") == {'FINISHED'}
    folder = tmp_path / "overlay"
    assert bpy.ops.motion_tensor.render_comparison(filepath=str(folder) + os.sep, resolution=128) == {'FINISHED'}
    picture = read_png(sorted(folder.iterdir())[20])
    colours = picture[figure(picture)]
    bluish, orange = colours[:, 2] > colours[:, 0] + 0.1, colours[:, 0] > colours[:, 2] + 0.1
    assert bluish.sum() > 200 and orange.sum() > 100  # the solid original and the translucent ghost
