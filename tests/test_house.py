"""House rules that a reviewer would otherwise check by hand."""

import ast
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CORE = ROOT / "motion_tensor"
#: The packages of the extension; its root package is called ``ext`` here.
PACKAGES = ("motion_tensor", "operators", "panels")
BLENDER_MODULES = {"bpy", "bpy_extras", "mathutils", "bmesh", "gpu", "addon_utils"}


def _module_files() -> dict[str, Path]:
    files = {"ext": ROOT / "__init__.py"}
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            parts = ("ext",) + path.relative_to(ROOT).with_suffix("").parts
            files[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return files


def _imports(name: str, path: Path, modules: set[str]):
    """``(line, module)`` for every import in the file, nested ones (inside functions) included.

    Relative imports are resolved against the module's package; ``from x import y`` imports
    ``x.y`` when that is a module; importing a module of another package imports that
    package's ``__init__`` first, as Python does.
    """
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), filename=str(path))):
        if isinstance(node, ast.Import):
            targets = ["ext." + a.name if a.name.split(".")[0] in PACKAGES else a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[:len(package.split(".")) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = "ext." + node.module if node.module.split(".")[0] in PACKAGES else node.module
            targets = [module] + [f"{module}.{a.name}" for a in node.names if f"{module}.{a.name}" in modules]
        else:
            continue
        for target in targets:
            parts = target.split(".")
            for k in range(1, len(parts) + 1):
                ancestor = ".".join(parts[:k])
                # the importer's own packages are mid-import already; another package's __init__ runs first
                if not name.startswith(ancestor + "."):
                    yield node.lineno, ancestor


def import_graph() -> dict[str, set[str]]:
    files = _module_files()
    return {name: {m for _, m in _imports(name, path, set(files)) if m in files and m != name}
            for name, path in files.items()}


def find_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Every strongly connected group of more than one module (Tarjan), each as a sorted list."""
    index, low, stack, on_stack, groups = {}, {}, [], set(), []

    def visit(node):
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for other in sorted(graph[node]):
            if other not in index:
                visit(other)
                low[node] = min(low[node], low[other])
            elif other in on_stack:
                low[node] = min(low[node], index[other])
        if low[node] == index[node]:
            group = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                group.append(member)
                if member == node:
                    break
            if len(group) > 1:
                groups.append(sorted(group))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return groups


def test_find_cycles_finds_a_cycle_through_lazy_imports():
    assert find_cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert find_cycles({"a": {"b"}, "b": set()}) == []


def test_the_graph_sees_imports_inside_functions():
    graph = import_graph()
    # operators/clips.py imports the core's formats inside execute only
    assert any(m.startswith("ext.motion_tensor") for m in graph["ext.operators.clips"])
    assert "ext.operators.scene_change" in graph["ext.operators.clips"]


def test_no_import_cycle_in_the_extension():
    assert find_cycles(import_graph()) == []


def test_core_never_imports_blender():
    files = _module_files()
    offenders = [f"{path.relative_to(ROOT)}:{line} imports {module}"
                 for name, path in files.items() if name.startswith("ext.motion_tensor")
                 for line, module in _imports(name, path, set(files)) if module.split(".")[0] in BLENDER_MODULES]
    assert offenders == []
    code = "import sys, motion_tensor; sys.exit('bpy' in sys.modules or 'mathutils' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code], cwd=ROOT).returncode == 0


def test_the_tensor_package_imports_nothing_from_analysis():
    """Analysis runs a model backwards and sits above the tensor package; nothing climbs back up to it."""
    climbs = sorted(f"{name} imports {module}" for name, modules in import_graph().items()
                    if name == "ext.motion_tensor.tensor" or name.startswith("ext.motion_tensor.tensor.")
                    for module in modules
                    if module == "ext.motion_tensor.analysis" or module.startswith("ext.motion_tensor.analysis."))
    assert climbs == []


def _calls(path: Path, name: str) -> list[int]:
    """Lines of ``path`` that call a function or method called ``name``."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    return [node.lineno for node in ast.walk(tree) if isinstance(node, ast.Call)
            and getattr(node.func, "attr", getattr(node.func, "id", None)) == name]


def test_the_blender_layer_leaves_rotation_geometry_to_the_core():
    """Nearest rotations and swings are motion_tensor.rotations' (with the determinant correction a
    hand-rolled ``u @ vt`` lacked); the operators call it instead of an SVD of their own."""
    offenders = [f"{path.relative_to(ROOT)}:{line}" for package in ("operators", "panels")
                 for path in sorted((ROOT / package).rglob("*.py")) for line in _calls(path, "svd")]
    assert offenders == []


MAX_CORE_LINES = 600


def test_core_files_hold_one_job_each():
    """At most 600 lines per core file, every one (issue 25 §5): formats, ratings, glitches, retarget,
    contacts, ... were split by job (reader, writer, units; scale, session, CSV, statistics, page;
    bone maps, transfer, feet; detection, foot fix)."""
    long = sorted(f"{path.relative_to(CORE).as_posix()}: {n} lines" for path in CORE.rglob("*.py")
                  if (n := len(path.read_text(encoding="utf-8").splitlines())) > MAX_CORE_LINES)
    assert long == []


#: Test folders that are not a core package: the Blender layer's suite and cross-cutting scenarios.
TEST_FOLDERS_BEYOND_THE_CORE = {"blender", "scenarios"}


def test_tests_mirror_the_core_packages():
    """A test of a core package lives in the folder named after it (issue 25 §3): tests/physics holds
    the physics tests; top-level test files test top-level core modules."""
    tests = ROOT / "tests"
    folders = {path.name for path in tests.iterdir() if path.is_dir() and path.name != "__pycache__"}
    packages = {path.parent.relative_to(CORE).parts[0] for path in CORE.glob("*/__init__.py")}
    assert folders - TEST_FOLDERS_BEYOND_THE_CORE <= packages, folders - packages
    flat = [path.name for path in tests.glob("test_*.py") if path.stem[len("test_"):] in packages]
    assert flat == [], f"{flat}: move them into the package's folder"
    names = [path.name for path in tests.rglob("test_*.py")]
    assert len(names) == len(set(names)), "test file names must stay unique (pytest's rootdir imports)"


# --- the Blender layer: io_anim_bvh's rule -----------------------------------------------------------

#: What a module holding operators (or the scene state's callbacks) imports at its top: Blender, and the
#: names, the state and the scene-change helper of the extension; all else is the work's.
OPERATOR_MODULE_IMPORTS = {"bpy", "bpy.props", "bpy_extras.io_utils", "ext.operators.names",
                           "ext.operators.state", "ext.operators.scene_change"}
MAX_BLENDER_LINES = 450


def _operator_modules() -> dict[str, Path]:
    """The modules of the Blender layer that define operators (``*_OT_*`` classes), and the scene state."""
    return {name: path for name, path in _module_files().items()
            if name == "ext.operators.state" or (name.startswith("ext.operators.") and any(
                isinstance(node, ast.ClassDef) and "_OT_" in node.name
                for node in ast.parse(path.read_text(encoding="utf-8")).body))}


def _top_level_imports(name: str, path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    top = {node.lineno for node in tree.body if isinstance(node, (ast.Import, ast.ImportFrom))}
    return {module for line, module in _imports(name, path, set(_module_files())) if line in top
            and module not in ("ext", "ext.operators", "__future__") and module != "bpy_extras"}


def _deferred_imports(function: ast.FunctionDef) -> list[ast.stmt]:
    return [node for node in ast.walk(function) if isinstance(node, (ast.Import, ast.ImportFrom))]


def test_operator_modules_import_blender_names_state_and_scene_change_only():
    """An operator module imports ``bpy``, the names, the state and the scene-change helper at its
    top, so that registering imports no work and no core (io_anim_bvh's ``__init__.py``)."""
    modules = _operator_modules()
    assert {"ext.operators.clips", "ext.operators.model", "ext.operators.retargeting"} <= set(modules)
    extra = {name: sorted(_top_level_imports(name, path) - OPERATOR_MODULE_IMPORTS) for name, path in modules.items()}
    assert {name: found for name, found in extra.items() if found} == {}
    # the state holds the PropertyGroups every module reads: it imports Blender and the names alone
    assert _top_level_imports("ext.operators.state", modules["ext.operators.state"]) <= {
        "bpy", "bpy.props", "ext.operators.names"}
    names = _module_files()["ext.operators.names"]
    assert not [n for n in ast.walk(ast.parse(names.read_text(encoding="utf-8")))
                if isinstance(n, (ast.Import, ast.ImportFrom))]


def test_each_callback_defers_one_import_of_its_work():
    """``execute``, ``invoke``, ``poll`` and the update callbacks import at most one module, the one
    that does their work, when they run; ``execute`` imports it from the extension."""
    offenders = []
    for name, path in _operator_modules().items():
        for function in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if not isinstance(function, ast.FunctionDef):
                continue
            deferred = _deferred_imports(function)
            where = f"{path.relative_to(ROOT)}:{function.lineno} {function.name}"
            if len(deferred) > 1 or any(isinstance(node, ast.ImportFrom) and len(node.names) > 1 for node in deferred):
                offenders.append(f"{where} defers {len(deferred)} imports")
            if function.name == "execute" and deferred and not (
                    isinstance(deferred[0], ast.ImportFrom) and deferred[0].level):
                offenders.append(f"{where} imports {ast.unparse(deferred[0])}, not a work module")
    assert offenders == []


def test_blender_layer_files_stay_a_room_each():
    """At most 450 lines per file of operators/ and panels/ (issue 25 §5)."""
    long = sorted(f"{path.relative_to(ROOT).as_posix()}: {n} lines" for package in ("operators", "panels")
                  for path in (ROOT / package).rglob("*.py")
                  if (n := len(path.read_text(encoding="utf-8").splitlines())) > MAX_BLENDER_LINES)
    assert long == []
