"""The map of docs/architecture.md holds: layers in folders, imports only downward, no
import cycles, no function a reader loses the thread in, one parameter schema."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("dcv_control", "dcv_plant_sim")
#: Layer of each subpackage: a module may import only from its own rank or below.
LAYERS = {
    "dcv_control.core": 0,
    "dcv_plant_sim.core": 1,
    "dcv_control.io": 2,
    "dcv_control.apps": 3,
    "dcv_control.ros": 4,
    "dcv_plant_sim.ros": 4,
}
MAX_FUNCTION_LINES = 120
#: The one exception: the compiled characteristic step is one numba function on purpose
#: (splitting it costs a call per node in the hot loop; see its comment).
LONG_FUNCTION_EXCEPTIONS = {"dcv_control.core.characteristic_kernel._characteristic_step"}


def _modules() -> dict[str, Path]:
    out = {}
    for pkg in PACKAGES:
        for f in (ROOT / pkg).rglob("*.py"):
            name = ".".join(f.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__")
            out[name] = f
    return out


def _imports(name: str, path: Path, known: set[str]) -> set[str]:
    """Package modules imported by ``name`` (TYPE_CHECKING and function-level included)."""
    found: set[str] = set()
    is_pkg = path.name == "__init__.py"
    for node in ast.walk(ast.parse(path.read_text())):
        targets: list[str] = []
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = name.split(".")
                keep = len(parts) - node.level + (1 if is_pkg else 0)
                base = ".".join(parts[:keep] + ([base] if base else []))
            targets = [base] + [f"{base}.{a.name}" for a in node.names]
        for t in targets:
            while t and t not in known:
                t = t.rpartition(".")[0]
            if t and t != name:
                found.add(t)
    return found


def _graph() -> dict[str, set[str]]:
    mods = _modules()
    known = set(mods)
    return {m: _imports(m, f, known) for m, f in mods.items()}


def _layer(module: str) -> int | None:
    for prefix, rank in LAYERS.items():
        if module == prefix or module.startswith(prefix + "."):
            return rank
    return None


def test_every_module_sits_in_a_layer() -> None:
    loose = [m for m in _modules() if _layer(m) is None and m not in PACKAGES]
    assert not loose, f"modules outside the layer folders: {loose}"


def test_imports_go_only_downward() -> None:
    upward = []
    for mod, deps in _graph().items():
        rank = _layer(mod)
        for dep in deps:
            dep_rank = _layer(dep)
            if rank is not None and dep_rank is not None and dep_rank > rank:
                upward.append(f"{mod} (layer {rank}) imports {dep} (layer {dep_rank})")
    assert not upward, "\n".join(upward)


def test_no_import_cycles() -> None:
    graph = _graph()
    state: dict[str, int] = {}
    stack: list[str] = []
    cycles: list[list[str]] = []

    def visit(v: str) -> None:
        state[v] = 1
        stack.append(v)
        for w in sorted(graph[v]):
            if state.get(w) == 1:
                cycles.append([*stack[stack.index(w) :], w])
            elif w not in state:
                visit(w)
        stack.pop()
        state[v] = 2

    for v in sorted(graph):
        if v not in state:
            visit(v)
    assert not cycles, "\n".join(" -> ".join(c) for c in cycles)


def test_the_layer_test_detects_an_upward_import(tmp_path: Path) -> None:
    """The check above can fail: an import of the ROS layer from core is caught."""
    f = tmp_path / "m.py"
    f.write_text("from dcv_control.ros import ros_io\n")
    deps = _imports("dcv_control.core.m", f, set(_modules()) | {"dcv_control.core.m"})
    assert "dcv_control.ros.ros_io" in deps
    assert _layer("dcv_control.ros.ros_io") > _layer("dcv_control.core.m")  # type: ignore[operator]


def test_no_function_over_the_screen_limit() -> None:
    long = []
    for mod, path in _modules().items():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = (node.end_lineno or node.lineno) - node.lineno + 1
                qual = f"{mod}.{node.name}"
                if n > MAX_FUNCTION_LINES and qual not in LONG_FUNCTION_EXCEPTIONS:
                    long.append(f"{qual}: {n} lines")
    assert not long, "\n".join(long)


@pytest.mark.parametrize("name", ["KernelError", "EstimateLike", "diagnostic_array"])
def test_names_are_defined_once(name: str) -> None:
    """One class per name at the seams (catching one KernelError catches them all)."""
    where = []
    for mod, path in _modules().items():
        for node in ast.parse(path.read_text()).body:
            if isinstance(node, (ast.ClassDef, ast.FunctionDef)) and node.name == name:
                where.append(mod)
    assert len(where) <= 1, f"{name} defined in {where}"


def test_dcv_node_modules_do_not_import_numba_or_scipy() -> None:
    """Importing the three DCV node modules (what their executables do before a node is
    built) imports neither numba (the hot loops come from the built ``_native``
    extension) nor scipy (solved designs only; a general system's nodes are imported
    only when ``system.file`` is set): these imports were 0.4-0.9 s of every start."""
    import subprocess
    import sys

    from dcv_control.core import jit

    if jit.NATIVE is None:
        pytest.skip("the _native extension is not built (numba is then the kernels)")
    code = (
        "import sys\n"
        "import dcv_control.ros.controller_node, dcv_control.ros.observer_node\n"
        "import dcv_plant_sim.ros.plant_sim_node\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] in ('numba', 'scipy')))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT
    )
    assert out.stdout.strip() == "[]", out.stdout[:500]


#: What the plant package may not import: the command-line apps and the controller side
#: of the core (the laws, the loop, the estimators, the paper's observer and controller).
CONTROLLER_SIDE = (
    "dcv_control.apps",
    "dcv_control.core.laws",
    "dcv_control.core.loop",
    "dcv_control.core.estimators",
    "dcv_control.core.observer",
    "dcv_control.core.controller",
)


def test_the_plant_package_is_a_leaf() -> None:
    """dcv_plant_sim imports only the core, io and the ROS helpers, never the controller
    side (``dcv-sim``, which runs a law, lives in dcv_control.apps)."""
    bad = [
        f"{mod} imports {dep}"
        for mod, deps in _graph().items()
        if mod.startswith("dcv_plant_sim")
        for dep in deps
        if any(dep == c or dep.startswith(c) for c in CONTROLLER_SIDE)
    ]
    assert not bad, "\n".join(bad)
    assert not (ROOT / "dcv_plant_sim" / "apps").exists()


def _law_names() -> set[str]:
    from dcv_control.core.laws import LAWS

    return set(LAWS)


def _names_a_law(path: Path, laws: set[str], classes: set[str]) -> list[str]:
    """Comparisons of a law-ish expression with a registered law's name, and uses of a
    concrete law class, in one file."""
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Compare):
            parts = [node.left, *node.comparators]
            names = {p.value for p in parts if isinstance(p, ast.Constant)}
            text = ast.unparse(node).lower()
            if names & laws and ("law" in text or "control" in text):
                found.append(f"{path.name}:{node.lineno}: {ast.unparse(node)}")
        elif isinstance(node, ast.Name) and node.id in classes:
            found.append(f"{path.name}:{node.lineno}: {node.id}")
        elif isinstance(node, ast.ImportFrom) and (node.module or "").startswith(
            "dcv_control.core.laws."
        ):
            if node.module not in ("dcv_control.core.laws.base",):
                found.append(f"{path.name}:{node.lineno}: imports {node.module}")
    return found


def test_no_law_is_named_outside_its_module_and_the_registry() -> None:
    """Outside ``core/laws/`` no module imports a concrete law, names its class or compares
    a law's name: what differs between laws is asked of the law (the template's hooks)."""
    from dcv_control.core.laws import LAWS

    laws, classes = _law_names(), {cls.__name__ for cls in LAWS.values()}
    found = []
    for mod, path in _modules().items():
        # the general system (docs/general_systems.md) has two controls of its own,
        # "paper" and "off", not behind the law seam
        if not mod.startswith(("dcv_control.core.laws", "dcv_control.core.general")):
            found += _names_a_law(path, laws, classes)
    assert not found, "\n".join(found)


def test_the_law_check_can_fail(tmp_path: Path) -> None:
    f = tmp_path / "m.py"
    f.write_text("def f(scenario):\n    return scenario.law == 'paper'\n")
    assert _names_a_law(f, {"paper"}, {"PaperLaw"})


MAX_FILE_LINES = 600


def test_no_source_file_over_the_limit() -> None:
    """Files of one concern: no Python file of the repository over 600 lines."""
    skip = {".venv", "build", "install", ".git"}
    files = [p for p in ROOT.rglob("*.py") if not skip & set(p.relative_to(ROOT).parts)]
    long = [
        f"{p.relative_to(ROOT)}: {n}"
        for p in files
        if (n := len(p.read_text().splitlines())) > MAX_FILE_LINES
    ]
    assert files and not long, "\n".join(long)


@pytest.mark.parametrize(
    ("module", "base", "registry"),
    [
        ("dcv_control.core.laws.base", "ControlLaw", "dcv_control.core.laws"),
        ("dcv_plant_sim.core.backends.base", "PlantBackend", "dcv_control.core.plant_backends"),
        ("dcv_plant_sim.core.sensors.base", "Sensor", "dcv_plant_sim.core.sensors"),
        ("dcv_control.core.estimators.base", "Estimator", "dcv_control.core.estimators"),
    ],
)
def test_every_seam_says_how_to_add_one(module: str, base: str, registry: str) -> None:
    """Each seam's base class docstring has the checklist, and its registry's module
    docstring points to it."""
    import importlib

    cls = getattr(importlib.import_module(module), base)
    doc = cls.__doc__ or ""
    assert "To add" in doc and "regist" in doc.lower(), f"{base} has no 'To add' checklist"
    reg_doc = importlib.import_module(registry).__doc__ or ""
    assert "add" in reg_doc.lower() and "regist" in reg_doc.lower(), registry
