"""Fixtures for tests that run inside Blender's Python (the ``bpy`` module).

These run in their own pytest process (see the Makefile): Blender crashes
(4.2) or hangs (4.5) at interpreter exit while classes are registered, so the
process ends with ``os._exit`` once pytest has reported.
"""

from __future__ import annotations

import os
import shutil

import pytest

# Blender reads its user folders (where extensions install) from HOME when bpy is imported:
# point it at a throw-away folder first, so tests never touch the real user's configuration.
_TEST_HOME = os.environ["HOME"] = __import__("tempfile").mkdtemp(prefix="motion-tensor-home-")

bpy = pytest.importorskip("bpy")

_exit_status = {"code": 0}


def pytest_sessionfinish(session, exitstatus):
    _exit_status["code"] = int(exitstatus)


def pytest_unconfigure(config):
    import sys
    sys.stdout.flush()
    sys.stderr.flush()
    # os._exit skips pytest's and tempfile's clean-up: the throw-away HOME (the installed extension,
    # ~70 MB a run) goes here.
    shutil.rmtree(_TEST_HOME, ignore_errors=True)
    os._exit(_exit_status["code"])


@pytest.fixture(scope="session", autouse=True)
def _files_of_a_passing_session_removed(request, tmp_path_factory):
    """The session's tmp_path folders (blends, renders, exported clips) go when every test passed;
    pytest would prune old ones at exit, which ``os._exit`` skips."""
    yield
    if request.session.testsfailed == 0:
        shutil.rmtree(tmp_path_factory.getbasetemp(), ignore_errors=True)


@pytest.fixture
def empty_scene():
    """A factory-fresh scene with nothing in it."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    return bpy.context.scene



# --- the MotionTensor extension, built by `make extension` and installed like a user would -----

REPO_ROOT = __import__("pathlib").Path(__file__).resolve().parents[2]
EXTENSION_MODULE = "bl_ext.user_default.motion_tensor"


def _manifest_version() -> str:
    import re
    text = (REPO_ROOT / "blender_manifest.toml").read_text(encoding="utf-8")
    return re.search(r'^version = "(.+)"', text, re.MULTILINE).group(1)


@pytest.fixture(scope="session")
def extension_zips() -> dict:
    """``make extension``'s zips by platform (``linux_x64`` ...), built once per session."""
    import subprocess
    result = subprocess.run(["make", "-s", "extension"], cwd=REPO_ROOT, capture_output=True, text=True)
    assert result.returncode == 0, f"make extension failed:\n{result.stdout}\n{result.stderr}"
    prefix = f"motion_tensor-{_manifest_version()}-"
    return {p.name[len(prefix):-len(".zip")]: p for p in (REPO_ROOT / "dist").glob(prefix + "*.zip")}


def _ensure_enabled():
    """Enable the installed extension if it is not (read_factory_settings disables add-ons)."""
    import addon_utils
    import sys
    if not addon_utils.check(EXTENSION_MODULE)[1]:
        addon_utils.enable(EXTENSION_MODULE, default_set=True, handle_error=None)
    assert hasattr(bpy.types.Scene, "motion_tensor"), "the extension did not register"
    return sys.modules[EXTENSION_MODULE]


@pytest.fixture(scope="session")
def extension(extension_zips):
    """The Linux zip installed with ``extensions.package_install_files`` into the test HOME, enabled.

    Its ``motion_tensor`` (the bundled core) and ``operators.bridge`` are imported;
    the extension is disabled (its classes unregistered) at the end of the session.
    """
    import importlib
    import addon_utils
    result = bpy.ops.extensions.package_install_files(
        filepath=str(extension_zips["linux_x64"]), repo="user_default", enable_on_install=True)
    assert result == {'FINISHED'}
    module = _ensure_enabled()
    importlib.import_module(EXTENSION_MODULE + ".motion_tensor.formats")
    importlib.import_module(EXTENSION_MODULE + ".operators.bridge")
    yield module
    addon_utils.disable(EXTENSION_MODULE, default_set=True, handle_error=None)


@pytest.fixture(scope="session")
def bridge(extension):
    """``operators.bridge`` of the installed extension."""
    return extension.operators.bridge


@pytest.fixture
def registered(extension):
    """The installed extension, enabled (again, if a factory reset disabled it)."""
    return _ensure_enabled()


@pytest.fixture
def clean_scene(registered):
    """An empty scene (home file without objects) with the extension enabled."""
    bpy.ops.wm.read_homefile(use_empty=True)
    return bpy.context.scene


# --- a scene with a built model (8 HDM05 clips), saved once and reopened per test -------------

@pytest.fixture(scope="session")
def built_blend(extension, mocap_dir, tmp_path_factory):
    """A .blend holding the 8 imported clips of ``model_clips`` and the model built from them."""
    from model_clips import import_clips
    bpy.ops.wm.read_homefile(use_empty=True)
    _ensure_enabled()  # session fixtures come first: an earlier test's factory reset may have disabled it
    import_clips(mocap_dir)
    assert bpy.ops.motion_tensor.build_model() == {'FINISHED'}
    path = tmp_path_factory.mktemp("model") / "built.blend"
    assert bpy.ops.wm.save_as_mainfile(filepath=str(path)) == {'FINISHED'}
    return path


@pytest.fixture
def scene(registered, built_blend):
    """The built scene, freshly reopened, with the in-memory model caches emptied."""
    registered.operators.packed_model._models.clear()
    registered.operators.packed_model._working.clear()
    bpy.ops.wm.open_mainfile(filepath=str(built_blend))
    return bpy.context.scene


@pytest.fixture(scope="session")
def names(extension):
    """``operators.names`` of the installed extension: the ID-property and slot names it writes."""
    return extension.operators.names


@pytest.fixture(scope="session")
def scene_change(extension):
    """``operators.scene_change`` of the installed extension: the scene's rate and range."""
    return extension.operators.scene_change


@pytest.fixture
def ops(registered):
    """``operators.work.synthesis`` of the installed extension: the synthesis on the target."""
    return registered.operators.work.synthesis


@pytest.fixture
def render(registered):
    """``operators.render`` of the installed extension: the display armatures."""
    return registered.operators.render


@pytest.fixture
def store(registered):
    """``operators.packed_model`` of the installed extension: the model packed in the scene."""
    return registered.operators.packed_model
