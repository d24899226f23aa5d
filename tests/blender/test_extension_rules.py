"""House rules of the Blender layer, read from the source: imports, areas, panels, operator returns.

These hold for every operator and panel, including ones added later, so they
are checked on the syntax tree rather than one behaviour at a time.
"""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
EXTENSION_FILES = [ROOT / "__init__.py", *sorted((ROOT / "operators").rglob("*.py")),
                   *sorted((ROOT / "panels").rglob("*.py"))]
#: Operators that only write files: no scene data changes, so no undo step.
FILE_WRITERS = {"motion_tensor.export_bvh", "motion_tensor.export_ratings", "motion_tensor.save_model",
                "motion_tensor.save_bone_map", "motion_tensor.export_retarget_bvh"}
#: Layout flags a draw function may set (they change how the panel draws, not the scene).
LAYOUT_FLAGS = {"use_property_split", "use_property_decorate", "enabled", "active", "alert",
                "scale_x", "scale_y"}


def _tree(path):
    return ast.parse(path.read_text(encoding="utf-8"), filename=str(path))


def _operator_classes():
    for path in sorted((ROOT / "operators").rglob("*.py")):
        for node in ast.walk(_tree(path)):
            if isinstance(node, ast.ClassDef) and "_OT_" in node.name:
                yield path, node


def _class_constant(node, name):
    for item in node.body:
        if isinstance(item, ast.Assign) and any(getattr(t, "id", None) == name for t in item.targets):
            return ast.literal_eval(item.value)
    return None


@pytest.mark.parametrize("path", EXTENSION_FILES, ids=lambda p: str(p.relative_to(ROOT)))
def test_extension_imports_its_own_modules_relatively(path):
    """It loads as ``bl_ext.<repo>.motion_tensor``: an absolute import of its own packages breaks."""
    own = {"motion_tensor", "operators", "panels"}
    for node in ast.walk(_tree(path)):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0:
            names = [node.module or ""]
        else:
            continue
        assert not [n for n in names if n.split(".")[0] in own], f"{path.name}:{node.lineno}"


@pytest.mark.parametrize("path", EXTENSION_FILES, ids=lambda p: str(p.relative_to(ROOT)))
def test_nothing_needs_an_area(path):
    """Headless (``--background``, the bpy module) ``context.area`` and friends are None."""
    for node in ast.walk(_tree(path)):
        if isinstance(node, ast.Attribute) and node.attr in ("area", "region", "space_data", "screen"):
            assert not (isinstance(node.value, ast.Name) and node.value.id == "context"), \
                f"{path.name}:{node.lineno} uses context.{node.attr}"


def test_operators_are_named_and_undoable_when_they_change_data():
    seen = set()
    for path, node in _operator_classes():
        idname = _class_constant(node, "bl_idname")
        options = _class_constant(node, "bl_options") or set()
        assert idname.startswith("motion_tensor."), f"{node.name}: {idname}"
        assert "REGISTER" in options, node.name
        if idname not in FILE_WRITERS:
            assert "UNDO" in options, f"{idname} changes scene data but has no undo step"
        seen.add(idname)
    assert {"motion_tensor.import_clips", "motion_tensor.build_model", "motion_tensor.synthesize",
            "motion_tensor.compare", "motion_tensor.render_comparison", "motion_tensor.load_model"} <= seen


def _runs_in_one_scene_change(function) -> bool:
    """Whether ``function`` runs its work in one ``with SceneChange(...) as change`` and returns
    ``change.result`` alone."""
    withs = [w for w in ast.walk(function) if isinstance(w, ast.With)
             and any(isinstance(i.context_expr, ast.Call) and getattr(i.context_expr.func, "id", None)
                     == "SceneChange" and i.optional_vars is not None for i in w.items)]
    if len(withs) != 1:
        return False
    name = next(i.optional_vars.id for i in withs[0].items if i.optional_vars is not None)
    return [ast.unparse(r.value) for r in ast.walk(function) if isinstance(r, ast.Return)] == [f"{name}.result"]


def test_every_operator_changes_the_scene_through_scene_change():
    """``execute`` runs its work in ``with SceneChange(self, context, ...) as change`` and returns
    ``change.result``, or returns ``run_change(self, context, failure, work)``, which does that for one
    work function: one place reports a failure, rolls back and returns {'CANCELLED'}."""
    run_change = next(f for f in _tree(ROOT / "operators" / "scene_change.py").body
                      if isinstance(f, ast.FunctionDef) and f.name == "run_change")
    assert _runs_in_one_scene_change(run_change)
    for path, node in _operator_classes():
        execute = next((f for f in node.body if isinstance(f, ast.FunctionDef) and f.name == "execute"), None)
        assert execute is not None, node.name
        returns = [r.value for r in ast.walk(execute) if isinstance(r, ast.Return)]
        through_run_change = len(returns) == 1 and isinstance(returns[0], ast.Call) \
            and getattr(returns[0].func, "id", None) == "run_change" \
            and [ast.unparse(a) for a in returns[0].args[:2]] == ["self", "context"]
        assert through_run_change or _runs_in_one_scene_change(execute), \
            f"{path.name}: {node.name} does not run in one SceneChange"
    sets = [n for p in (ROOT / "operators").rglob("*.py") for n in ast.walk(_tree(p))
            if isinstance(n, ast.Set) and any(getattr(e, "value", None) == "CANCELLED" for e in n.elts)]
    assert len(sets) == 1  # the one in scene_change.py


def test_clip_formats_come_from_the_core_table():
    """No list of clip suffixes in the Blender layer: the file browser's filter is the core's."""
    for path in EXTENSION_FILES:
        constants = [n.value for n in ast.walk(_tree(path)) if isinstance(n, ast.Constant) and isinstance(n.value, str)]
        assert not [c for c in constants if ".amc" in c.lower() or ";*." in c], path.name
    clips = (ROOT / "operators" / "clips.py").read_text(encoding="utf-8")
    assert "self.filter_glob = clip_file_filter()" in clips


def _work_function(path, execute):
    """The work function an operator's ``execute`` runs: ``module.function``, called or handed to
    ``run_change``, after its one deferred ``from .work import module`` (or ``from . import module``)."""
    imported = next(n for n in ast.walk(execute) if isinstance(n, ast.ImportFrom))
    module = imported.names[0].name
    folder = path.parent / (imported.module or "") if imported.level == 1 else path.parent.parent
    # called, or handed to run_change
    work = next(n for n in ast.walk(execute) if isinstance(n, ast.Attribute)
                and getattr(n.value, "id", None) == module)
    tree = _tree(folder / f"{module}.py")
    return next(f for f in tree.body if isinstance(f, ast.FunctionDef) and f.name == work.attr)


def test_long_operators_show_progress():
    long_running = {"motion_tensor.import_clips", "motion_tensor.build_model", "motion_tensor.render_comparison"}
    found = set()
    for path, node in _operator_classes():
        idname = _class_constant(node, "bl_idname")
        if idname in long_running:
            execute = next(f for f in node.body if isinstance(f, ast.FunctionDef) and f.name == "execute")
            used = {n.attr for n in ast.walk(_work_function(path, execute)) if isinstance(n, ast.Attribute)}
            assert {"progress_begin", "progress_update", "progress_end"} <= used, idname
            found.add(idname)
    assert found == long_running


def test_panels_only_draw():
    """Panel and list code reads the scene and lays out widgets; it never writes data or runs operators."""
    tree = _tree(ROOT / "panels" / "sidebar.py")
    for node in ast.walk(tree):
        if not isinstance(node, ast.FunctionDef):
            continue
        # dicts the function builds for itself (e.g. one box per mode) may be filled
        own_dicts = {t.id for n in ast.walk(node) if isinstance(n, ast.Assign) and isinstance(n.value, ast.Dict)
                     for t in n.targets if isinstance(t, ast.Name)}
        for inner in ast.walk(node):
            targets = inner.targets if isinstance(inner, ast.Assign) else \
                [inner.target] if isinstance(inner, (ast.AugAssign, ast.AnnAssign)) else []
            for target in targets:
                if isinstance(target, ast.Attribute):
                    operator_button = isinstance(target.value, ast.Call) and \
                        getattr(target.value.func, "attr", None) == "operator"
                    assert target.attr in LAYOUT_FLAGS or operator_button, \
                        f"sidebar.py:{inner.lineno} sets {target.attr}"
                if isinstance(target, ast.Subscript):
                    assert getattr(target.value, "id", None) in own_dicts, f"sidebar.py:{inner.lineno} writes an item"
            if isinstance(inner, ast.Call) and isinstance(inner.func, ast.Attribute):
                text = ast.unparse(inner.func)
                assert not text.startswith("bpy.ops") and inner.func.attr not in (
                    "add", "remove", "clear", "new", "update", "frame_set"), f"sidebar.py:{inner.lineno}: {text}"


def test_bridge_keys_and_reads_in_bulk():
    """Actions are written with ``foreach_set`` and read back from F-curves, never frame by frame."""
    called = {n.func.attr for path in (ROOT / "operators" / "bridge").glob("*.py") for n in ast.walk(_tree(path))
              if isinstance(n, ast.Call) and isinstance(n.func, ast.Attribute)}
    assert "foreach_set" in called and "foreach_get" in called
    assert not called & {"frame_set", "keyframe_insert", "insert"}, called & {"frame_set", "keyframe_insert", "insert"}
