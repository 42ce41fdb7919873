"""The never-rules of the house (docs/ARCHITECTURE.md), held by tests.

* the import graph of every project package has no circle, function-local imports included;
* ``crane_core`` imports neither application; ``laydown_opt`` and ``liftoff`` never import
  each other;
* importing the verifier loads nothing of the planner, the smoother, the release loop, the
  execution check, the figures or the lift-off simulator (fresh interpreter, ``sys.modules``);
* the physics model imports no solver, drive or figure code;
* the motion-sample module (the one sample type, the one quintic Hermite) imports numpy
  only, and no other module defines a quintic Hermite;
* library code never switches the matplotlib backend nor uses pyplot's global state.

The graph is built from the source text with :mod:`ast`, so an import hidden in a function
body counts like one at the top of a module.
"""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("crane_core", "laydown_opt", "liftoff")


def _modules() -> dict[str, Path]:
    mods = {}
    for pkg in PACKAGES:
        for f in sorted((ROOT / pkg).rglob("*.py")):
            parts = list(f.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            mods[".".join(parts)] = f
    return mods


MODULES = _modules()


def _resolve(mod: str, path: Path, node: ast.ImportFrom) -> str:
    if not node.level:
        return node.module or ""
    base = mod.split(".")
    if path.name != "__init__.py":
        base = base[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def import_graph() -> dict[str, set[str]]:
    """module -> project modules it imports (anywhere in its text)."""
    graph: dict[str, set[str]] = {}
    for mod, path in MODULES.items():
        deps: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = _resolve(mod, path, node)
                targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in MODULES else base
                           for a in node.names]
            else:
                continue
            for t in targets:
                while t and t not in MODULES:       # a name inside a module: the module
                    t = t.rpartition(".")[0]
                if t and t != mod:
                    deps.add(t)
        graph[mod] = deps
    return graph


GRAPH = import_graph()


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []
    counter = [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    sys.setrecursionlimit(10000)
    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def _closure(start: str) -> set[str]:
    seen, todo = set(), [start]
    while todo:
        v = todo.pop()
        for w in GRAPH.get(v, ()):
            if w not in seen:
                seen.add(w)
                todo.append(w)
    return seen


def test_the_graph_sees_function_local_imports():
    # the detector itself: a known function-local import is an edge
    assert "liftoff.control" in GRAPH["liftoff.model"]
    assert "laydown_opt.planner.diagnosis" in GRAPH["laydown_opt.planner.solve"]
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_no_import_circles():
    assert _cycles(GRAPH) == []


@pytest.mark.parametrize("pkg, forbidden", [
    ("crane_core", ("laydown_opt", "liftoff")),
    ("laydown_opt", ("liftoff",)),
    ("liftoff", ("laydown_opt",)),
])
def test_layer_contracts(pkg, forbidden):
    bad = sorted((m, d) for m, deps in GRAPH.items() if m.split(".")[0] == pkg
                 for d in deps if d.split(".")[0] in forbidden)
    assert bad == []


MODEL_FORBIDDEN = ("laydown_opt.planner", "laydown_opt.drive", "laydown_opt.figures",
                   "laydown_opt.execution", "laydown_opt.release", "laydown_opt.verify",
                   "laydown_opt.pipeline", "laydown_opt.batch", "laydown_opt.cli")


def test_the_model_imports_no_solver_drive_or_figure_code():
    for mod in (m for m in MODULES if m.startswith("laydown_opt.model")):
        reach = _closure(mod)
        assert not [d for d in reach if d.startswith(MODEL_FORBIDDEN)], mod
        text = MODULES[mod].read_text(encoding="utf-8")
        for word in ("nlpsol", "import ruckig", "matplotlib"):
            assert word not in text, (mod, word)


def test_the_motion_module_imports_numpy_only_and_owns_the_one_hermite():
    tree = ast.parse(MODULES["laydown_opt.motion"].read_text(encoding="utf-8"))
    imported = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            imported |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            imported.add((node.module or "").split(".")[0])
    assert imported <= {"__future__", "collections", "dataclasses", "numpy"}, imported
    assert GRAPH["laydown_opt.motion"] == set()
    owners = sorted(mod for mod, path in MODULES.items()
                    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8")))
                    if isinstance(node, ast.FunctionDef)
                    and node.name in ("hermite_quintic", "quintic_coefficients"))
    assert owners == ["laydown_opt.motion", "laydown_opt.motion"]


VERIFY_FORBIDDEN = ("laydown_opt.planner", "laydown_opt.drive.smoothing", "laydown_opt.release",
                    "laydown_opt.execution", "laydown_opt.figures", "laydown_opt.pipeline",
                    "liftoff", "matplotlib")


def test_the_verifier_loads_nothing_of_the_planner_smoother_or_simulators():
    code = "import json, sys; import laydown_opt.verify; print(json.dumps(sorted(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                         text=True, check=True).stdout
    loaded = json.loads(out)
    assert "laydown_opt.verify" in loaded and "laydown_opt.model.dynamics" in loaded
    bad = [m for m in loaded if m == "liftoff" or m.startswith(VERIFY_FORBIDDEN)]
    assert bad == []


def test_the_package_face_is_lazy():
    # (liftoff's face is eager: its function ``simulate`` shares its module's name)
    code = ("import json, sys; import laydown_opt, crane_core; "
            "print(json.dumps(sorted(sys.modules)))")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                         text=True, check=True).stdout
    loaded = set(json.loads(out))
    for heavy in ("casadi", "matplotlib", "ruckig", "laydown_opt.planner.problem"):
        assert heavy not in loaded, heavy


def test_library_code_never_switches_the_matplotlib_backend():
    offenders = []
    for mod, path in MODULES.items():
        text = path.read_text(encoding="utf-8")
        if "matplotlib.use(" in text or "import matplotlib.pyplot" in text:
            offenders.append(mod)
    assert offenders == []


def test_one_config_error_class():
    import crane_core
    import laydown_opt
    import liftoff

    assert laydown_opt.ConfigError is liftoff.ConfigError is crane_core.ConfigError
    assert laydown_opt.G == liftoff.G == crane_core.G
