"""The README's recipe for the extension with the `bpy` module, verbatim, in new processes with a HOME of
their own (issue 23 #11): installed once, enabled in every later process."""

import os
import subprocess
import sys

from conftest import REPO_ROOT

SECTION = "With the `bpy` module (`pip install bpy`"


def _snippets():
    readme = (REPO_ROOT / "README.md").read_text(encoding="utf-8")
    assert SECTION in readme, "README does not say how to install the extension for the bpy module"
    blocks = readme.split(SECTION, 1)[1].split("```python\n")[1:3]
    return [block.split("```", 1)[0] for block in blocks]


def _run(code, home):
    """``code`` in a new Python process with ``home`` as HOME, from the repository root."""
    return subprocess.run([sys.executable, "-c", code], cwd=REPO_ROOT, capture_output=True, text=True,
                          env={**os.environ, "HOME": str(home)}, timeout=600)


def test_the_readme_installs_the_extension_once_and_enables_it_in_a_new_process(extension_zips, tmp_path):
    install, use = _snippets()
    assert (REPO_ROOT / "dist" / "motion_tensor-0.1.0-linux_x64.zip").is_file()  # the name the README gives
    done = _run(install, tmp_path)
    assert done.returncode == 0, done.stderr
    plain = _run("import bpy\nprint(bpy.ops.motion_tensor.build_model.poll())", tmp_path)
    assert plain.returncode != 0 and "could not be found" in plain.stderr  # what the README warns of
    shown = _run(use, tmp_path)
    assert shown.returncode == 0 and shown.stdout.strip().splitlines()[-1] == "True", shown.stderr
    # Enabling by name needs no saved preferences.
    fresh = tmp_path / "no saved preferences"
    fresh.mkdir()
    assert _run(install.split("bpy.ops.wm.save_userpref()")[0], fresh).returncode == 0
    enabled = _run(use, fresh)
    assert enabled.returncode == 0 and enabled.stdout.strip().splitlines()[-1] == "True", enabled.stderr
    # The README's other route, the saved preferences, on the releases it names.
    if bpy_version() >= (4, 5):
        alternative = next(line.split(": ", 1)[1].split(" (")[0] for line in use.splitlines()
                           if "read_userpref" in line)
        loaded = _run(f"import bpy\n{alternative}\nprint(bpy.ops.motion_tensor.build_model.poll())", tmp_path)
        assert loaded.returncode == 0 and loaded.stdout.strip().splitlines()[-1] == "True", loaded.stderr


def bpy_version() -> tuple[int, int]:
    """The bpy module's release, read in a process of its own (this one must not import it early)."""
    shown = subprocess.run([sys.executable, "-c", "import bpy; print(*bpy.app.version[:2])"],
                           capture_output=True, text=True, timeout=600)
    return tuple(int(v) for v in shown.stdout.split()[-2:])
