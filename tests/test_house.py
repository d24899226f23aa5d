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


#: Core files longer than a room should be, being split by their owners (issue 25 §5); the list
#: only shrinks.
LONG_CORE_FILES = {"physics/contacts.py", "retarget.py"}
MAX_CORE_LINES = 600


def test_core_files_hold_one_job_each():
    """At most 600 lines per core file (formats, ratings, ... were split by job: reader, writer, units,
    scale, session, CSV, statistics, page)."""
    long = sorted(f"{path.relative_to(CORE).as_posix()}: {n} lines" for path in CORE.rglob("*.py")
                  if (n := len(path.read_text(encoding="utf-8").splitlines())) > MAX_CORE_LINES
                  and path.relative_to(CORE).as_posix() not in LONG_CORE_FILES)
    assert long == []
