"""The extension as users get it: manifest, per-platform zips, install, enable, disable."""

import os
import re
import subprocess
import sys
import tomllib
import zipfile

from pathlib import Path

import bpy
import pytest

REPO_ROOT = Path(__file__).resolve().parents[2]
EXTENSION_MODULE = "bl_ext.user_default.motion_tensor"

PLATFORM_WHEEL_TAGS = {
    "linux-x64": "manylinux_2_17_x86_64",
    "windows-x64": "win_amd64",
    "macos-x64": "macosx_10_13_x86_64",
    "macos-arm64": "macosx_12_0_arm64",
}


@pytest.fixture(scope="module")
def manifest():
    with open(REPO_ROOT / "blender_manifest.toml", "rb") as f:
        return tomllib.load(f)


def pinned(name: str) -> str:
    text = (REPO_ROOT / "requirements.txt").read_text(encoding="utf-8")
    return re.search(rf"^{name}==(\S+)", text, re.MULTILINE).group(1)


def pinned_scipy() -> str:
    return pinned("scipy")


def test_manifest_declares_the_extension(manifest):
    assert manifest["schema_version"] == "1.0.0"
    assert manifest["id"] == "motion_tensor" and manifest["type"] == "add-on"
    assert manifest["blender_version_min"] == "4.2.0"
    assert manifest["license"] == ["SPDX:GPL-3.0-or-later"]
    assert manifest["name"] and manifest["tagline"] and manifest["maintainer"] and manifest["tags"]
    assert manifest["permissions"]["files"]


def pure_python_wheels(names):
    return sorted(n for n in names if n.endswith("-py3-none-any.whl"))


def test_manifest_bundles_pinned_scipy_for_every_platform_and_python(manifest):
    assert sorted(manifest["platforms"]) == sorted(PLATFORM_WHEEL_TAGS)
    wheels = {os.path.basename(w) for w in manifest["wheels"]}
    expected = {f"scipy-{pinned_scipy()}-{py}-{py}-{tag}" for py in ("cp311", "cp313")
                for tag in PLATFORM_WHEEL_TAGS.values()}
    platform_wheels = wheels - set(pure_python_wheels(wheels))
    assert {w.split(".manylinux2014")[0].removesuffix(".whl") for w in platform_wheels} == expected
    assert pure_python_wheels(wheels) == [f"threadpoolctl-{pinned('threadpoolctl')}-py3-none-any.whl"]
    assert not any(w.startswith("numpy") for w in wheels), "Blender ships numpy"


def test_one_validated_zip_per_platform_with_only_its_wheels(extension_zips, manifest):
    assert sorted(extension_zips) == sorted(p.replace("-", "_") for p in PLATFORM_WHEEL_TAGS)
    for platform, tag in PLATFORM_WHEEL_TAGS.items():
        path = extension_zips[platform.replace("-", "_")]
        assert 40e6 < path.stat().st_size < 100e6, (path, path.stat().st_size)
        names = zipfile.ZipFile(path).namelist()
        wheels = sorted(n for n in names if n.endswith(".whl") and n not in pure_python_wheels(names))
        assert len(wheels) == 2 and all(tag in w for w in wheels), (platform, wheels)
        assert [n.split("/")[-1].split("-")[0] for n in pure_python_wheels(names)] == ["threadpoolctl"]
        assert {"__init__.py", "blender_manifest.toml", "README.md", "operators/bridge/keys.py",
                "operators/clips.py", "operators/state.py", "panels/sidebar.py",
                "motion_tensor/__init__.py", "motion_tensor/formats/bvh/read.py"} <= set(names)
        assert not any("__pycache__" in n for n in names)


def test_the_zip_holds_only_the_extension(extension_zips):
    """The add-on, the core, the wheels and the README/licence: no tests, benchmarks or scripts."""
    shipped = {"blender_manifest.toml", "__init__.py", "README.md", "LICENSE", "operators", "panels",
               "motion_tensor", "wheels"}
    repository = {p.name for p in REPO_ROOT.iterdir() if not p.name.startswith(".")}
    # the add-on's Python files git knows (files made after the zip was built may be missing from it)
    tops = ("__init__.py", "operators", "panels", "motion_tensor")
    listed = subprocess.run(["git", "ls-files", "--", *tops], cwd=REPO_ROOT, capture_output=True, text=True)
    tracked = [n for n in listed.stdout.split() if n.endswith(".py") and (REPO_ROOT / n).exists()]
    untracked = {str(p.relative_to(REPO_ROOT)) for top in tops[1:] for p in (REPO_ROOT / top).rglob("*.py")}
    assert "operators/state.py" in tracked
    for path in extension_zips.values():
        names = zipfile.ZipFile(path).namelist()
        assert {n.split("/")[0] for n in names} <= shipped, sorted({n.split("/")[0] for n in names} - shipped)
        python = {n for n in names if n.endswith(".py")}
        assert python <= set(tracked) | untracked, sorted(python - set(tracked) - untracked)
        assert set(tracked) <= python, sorted(set(tracked) - python)
    assert {"scripts", "tests", "benchmarks"} <= repository  # what the exclusions keep out exists


def test_installed_into_the_test_home_and_enabled(registered):
    extension = registered
    assert extension.__name__ == EXTENSION_MODULE
    assert extension.__file__.startswith(os.environ["HOME"])
    assert bpy.context.preferences.addons.find(EXTENSION_MODULE) >= 0
    assert extension.motion_tensor.__file__.startswith(os.path.dirname(extension.__file__))


def test_the_wheel_for_this_python_is_unpacked_and_imports(registered):
    site_packages = [p for p in sys.path if "extensions" in p and p.endswith("site-packages")]
    assert len(site_packages) == 1 and site_packages[0].startswith(os.environ["HOME"])
    tag = f"cp{sys.version_info.major}{sys.version_info.minor}"
    dist_info = [n for n in os.listdir(site_packages[0]) if n.startswith(f"scipy-{pinned_scipy()}")]
    assert len(dist_info) == 1
    assert [n for n in os.listdir(site_packages[0]) if n.startswith("threadpoolctl-")] == \
        [f"threadpoolctl-{pinned('threadpoolctl')}.dist-info"]
    wheel_file = open(os.path.join(site_packages[0], dist_info[0], "WHEEL"), encoding="utf-8").read()
    assert f"Tag: {tag}-{tag}-" in wheel_file
    # The bundled scipy, alone on the path, works with the numpy next to this Blender.
    code = ("import sys; sys.path.insert(0, sys.argv[1]); import scipy.spatial.transform as t; "
            "assert t.__file__.startswith(sys.argv[1]), t.__file__; "
            "print(t.Rotation.from_rotvec([0, 0, 1]).as_quat().round(3))")
    result = subprocess.run([sys.executable, "-c", code, site_packages[0]],
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "[0.    0.    0.479 0.878]"


def test_operators_register_what_their_mixins_declare(registered):
    """A file operator's file kind (filename_ext, the hidden filter_glob) and the file browser's invoke
    come from shared mixins: Blender registers a mixin's property annotations on each operator."""
    kinds = {"export_bvh": ".bvh", "export_retarget_bvh": ".bvh", "save_model": ".npz", "load_model": ".npz",
             "import_ratings": ".csv", "export_ratings": ".csv", "load_bone_map": ".json", "save_bone_map": ".json"}
    for name, extension in kinds.items():
        glob = getattr(bpy.ops.motion_tensor, name).get_rna_type().properties["filter_glob"]
        assert (glob.default, glob.is_hidden) == ("*" + extension, True), name
        assert getattr(bpy.types, f"MOTION_TENSOR_OT_{name}").filename_ext == extension, name
    load_map = bpy.ops.motion_tensor.load_bone_map.get_rna_type().properties
    assert {"source", "target", "filepath", "filter_glob"} <= set(load_map.keys())
    # the mixin's source and target come first, as Retarget declared them (the redo panel's order)
    retarget = [p.identifier for p in bpy.ops.motion_tensor.retarget.get_rna_type().properties][1:]
    assert retarget == ["source", "target", "fix_feet", "rigify_ik", "use_nla", "root_motion", "match_scene_timing"]
    for name in ("batch_retarget", "render_comparison", "render_rating_session"):
        operator = getattr(bpy.types, f"MOTION_TENSOR_OT_{name}")
        assert operator.invoke is registered.operators.scene_change.OpensFileBrowser.invoke, name


def test_registration_imports_no_core_and_disable_unregisters(extension):
    # A fresh Blender process with the same HOME: enabling must not import the core (or scipy).
    code = (
        "import sys, bpy, addon_utils\n"
        f"addon_utils.enable({EXTENSION_MODULE!r}, default_set=True, handle_error=None)\n"
        "ok = hasattr(bpy.types, 'MOTION_TENSOR_OT_import_clips') and hasattr(bpy.types.Scene, 'motion_tensor')\n"
        f"core = [m for m in sys.modules if m.startswith({EXTENSION_MODULE!r} + '.motion_tensor')]\n"
        f"addon_utils.disable({EXTENSION_MODULE!r}, default_set=True, handle_error=None)\n"
        "gone = not hasattr(bpy.types, 'MOTION_TENSOR_OT_import_clips') and "
        "not hasattr(bpy.types.Scene, 'motion_tensor')\n"
        "print('RESULT', ok, core, gone, 'scipy' in sys.modules, flush=True)\n"
        "import os; os._exit(0)\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            env={**os.environ, "HOME": os.environ["HOME"]}, timeout=300)
    lines = [line for line in result.stdout.splitlines() if line.startswith("RESULT")]
    assert lines == ["RESULT True [] True False"], result.stdout + result.stderr
