"""The README's two scripts on an ordinary folder (issue 23 #5): two styles, uneven takes, short clips.

The folder is written into a temporary directory from the shared HDM05 clips:
BVH files cut to their first second, bd with three grabHighR takes and the
others with two, so Common keeps two of every actor and style and the model
is shorter than the 50 frames the scripts once hard-coded.
"""

import os
import subprocess
import sys

import bpy
import pytest

from model_clips import EXAMPLES, run_headless_script

TAKES = {
    "grabHighR": ["HDM_bd_grabHighR_001_120", "HDM_bd_grabHighR_002_120", "HDM_bd_grabHighR_003_120",
                  "HDM_bk_grabHighR_005_120", "HDM_bk_grabHighR_006_120"],
    "depositFloorR": ["HDM_bd_depositFloorR_001_120", "HDM_bd_depositFloorR_002_120",
                      "HDM_bk_depositFloorR_007_120", "HDM_bk_depositFloorR_008_120"],
}
SECONDS = 1.0
UNUSED = "HDM_bd_grabHighR_003_120"


@pytest.fixture(scope="module")
def uneven_folder(extension, mocap_dir, tmp_path_factory):
    core = extension.motion_tensor
    folder = tmp_path_factory.mktemp("uneven") / "clips"
    folder.mkdir()
    for style, names in TAKES.items():
        for name in names:
            motion = core.formats.load(mocap_dir / "hdm05" / "cut_amc" / style / f"{name}.amc")
            core.formats.save_bvh(motion[:int(SECONDS * motion.fps)], folder / f"{name}.bvh")
    return folder


def test_the_headless_script_saves_its_blend_on_a_short_uneven_model(registered, uneven_folder, tmp_path,
                                                                       monkeypatch, capsys):
    out = tmp_path / "out"
    run_headless_script(uneven_folder, out, monkeypatch)
    printed = capsys.readouterr().out
    assert "kept 2 of 2–3 takes per actor and style (common); 1 clips unused" in printed
    settings = bpy.context.scene.motion_tensor
    assert settings.tensor_shape.endswith("actor 2 x style 2 x repetition 2")
    n_frames = next(r.maximum for r in settings.mode_ranks if r.name == "frame")
    assert n_frames < 50  # the frames the script once rendered do not exist here
    assert "E_mot" in printed and (out / "compare.png").stat().st_size > 1000
    bpy.ops.wm.open_mainfile(filepath=str(out / "motion_model.blend"))
    assert len(bpy.context.scene.motion_tensor.clips) == 9


def test_the_core_script_keeps_the_common_takes(uneven_folder, tmp_path):
    out = tmp_path / "out"
    result = subprocess.run([sys.executable, str(EXAMPLES / "core_api.py"), str(uneven_folder), str(out)],
                            cwd=tmp_path, capture_output=True, text=True,
                            env={**os.environ, "PYTHONPATH": str(EXAMPLES.parents[2])})
    assert result.returncode == 0, result.stderr
    assert f"kept 2 of 2–3 takes per actor and style (common); 1 clips unused: {UNUSED}" in result.stdout
    assert "% memory: E_total" in result.stdout
    assert (out / "style_blend.bvh").read_text().startswith("HIERARCHY")
    assert (out / "motion_model.npz").stat().st_size > 10_000

