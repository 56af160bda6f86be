"""The package layout (issue 15): layers, no import cycle, no planner import inside a function,
size limits, and a docstring on every subpackage. The graph is built from the source (AST), so
an import hidden in a function counts like any other."""

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "planner"
MAX_MODULE_LINES = 400
MAX_FUNCTION_LINES = 80

# layer of each module, by its dotted name below ``planner``: a module imports only its own
# layer and lower ones (the order of the pipeline: model -> planners -> analysis -> app -> report)
SHARED = 0
LAYERS = {
    "errors": SHARED,
    "numerics": SHARED,  # numpy's kernels pinned before numpy loads (planner/__init__.py)
    "config": SHARED,
    "limits": SHARED,
    "ipopt_options": SHARED,
    "options": SHARED,
    "terminate": SHARED,  # SIGTERM as an exception (the CLI)
    "exit_status": 10,  # how a CLI command ends (beside cli)
    "arguments": 10,  # the CLI's argument checks (beside cli)
    "model": 1,
    "record": 2,  # the result record: built from the model, read by everything above
    "info": 2,
    "planners": 3,
    "analysis": 4,
    "registry": 5,
    "problems": 6,
    "solving": 7,
    "suite": 8,
    "view": 8,
    "animate": 9,
    "report": 9,
    "saved": 7,  # a saved record read back with its problem (beside solving)
    "export": 2,  # a record's samples as CSV or NPZ (beside record)
    "record_file": 2,  # a record file read back and checked (beside record; --warm-start reads it too)
    "figures": 10,  # a command's figures (beside cli)
    "record_commands": 10,  # plot, export, animate --record (beside cli)
    "cli": 10,
    "__main__": 11,
    "": 11,  # planner/__init__.py
}


def _modules() -> dict[str, Path]:
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = list(path.relative_to(PACKAGE).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _target(name: str, modules) -> str | None:
    """The planner module an absolute ``planner.x.y[.attr]`` import resolves to."""
    if name != "planner" and not name.startswith("planner."):
        return None
    parts = name.split(".")[1:]
    while parts and ".".join(parts) not in modules:
        parts = parts[:-1]
    return ".".join(parts)


def _imports(path: Path, modules) -> list[tuple[str, int, bool]]:
    """(imported module, line, inside a function) of every planner import of a file."""
    tree = ast.parse(path.read_text())
    inner = {
        id(node)
        for fn in ast.walk(tree)
        if isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef))
        for node in ast.walk(fn)
    }
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            assert node.level == 0, f"{path}:{node.lineno}: relative import (the layout uses absolute ones)"
            base = node.module or ""
            names = [f"{base}.{a.name}" for a in node.names]  # a submodule or an attribute of base
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        else:
            continue
        for name in names:
            target = _target(name, modules)
            if target is not None:
                out.append((target, node.lineno, id(node) in inner))
    return out


def _layer(module: str) -> int:
    return LAYERS[module.split(".")[0]]


@pytest.fixture(scope="module")
def graph():
    modules = _modules()
    return modules, {m: _imports(p, modules) for m, p in modules.items()}


def test_every_module_has_a_layer(graph):
    modules, _ = graph
    missing = sorted({m.split(".")[0] for m in modules} - set(LAYERS))
    assert not missing, f"modules without a layer in tests/test_layout.py: {missing}"


def test_no_planner_import_inside_a_function(graph):
    modules, edges = graph
    bad = [f"{modules[m]}:{line}: imports planner.{t}" for m, es in edges.items() for t, line, inner in es if inner]
    assert not bad, "\n".join(bad)


def test_a_lower_layer_never_imports_a_higher_one(graph):
    modules, edges = graph
    bad = [
        f"{modules[m]}:{line}: {m} (layer {_layer(m)}) imports {t} (layer {_layer(t)})"
        for m, es in edges.items()
        for t, line, _ in es
        if t and _layer(t) > _layer(m) and not t.startswith(m + ".") and m != ""
    ]
    assert not bad, "\n".join(bad)


def test_no_import_cycle(graph):
    modules, edges = graph
    # a package's __init__ is not an edge into its modules (importing planner.model.robot runs
    # planner/model/__init__.py, which imports nothing)
    succ = {m: sorted({t for t, _, _ in es if t and t != m}) for m, es in edges.items()}
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(m):
        state[m] = 1
        stack.append(m)
        for t in succ.get(m, ()):
            if state.get(t) == 1:
                raise AssertionError("import cycle: " + " -> ".join([*stack[stack.index(t) :], t]))
            if t not in state:
                visit(t)
        stack.pop()
        state[m] = 2

    for m in sorted(succ):
        if m not in state:
            visit(m)


def test_package_inits_import_only_below_them(graph):
    # planner/__init__.py re-exports the robot; a subpackage's __init__ imports nothing
    modules, edges = graph
    for m, path in modules.items():
        if path.name == "__init__.py" and m:
            assert not edges[m], f"{path} imports {edges[m]}"


def test_module_and_function_sizes(graph):
    modules, _ = graph
    long_modules = [
        f"{p}: {n} lines" for p in modules.values() if (n := len(p.read_text().splitlines())) > MAX_MODULE_LINES
    ]
    long_functions = [
        f"{p}:{fn.lineno}: {fn.name} has {fn.end_lineno - fn.lineno + 1} lines"
        for p in modules.values()
        for fn in ast.walk(ast.parse(p.read_text()))
        if isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef))
        and fn.end_lineno - fn.lineno + 1 > MAX_FUNCTION_LINES
    ]
    assert not long_modules + long_functions, "\n".join(long_modules + long_functions)


def test_every_subpackage_says_what_lives_there(graph):
    modules, _ = graph
    for m, path in modules.items():
        if path.name == "__init__.py":
            doc = ast.get_docstring(ast.parse(path.read_text())) or ""
            assert len(doc.split()) >= 8, f"{path}: no docstring saying what lives in the package"
            for sub in sorted(path.parent.glob("*.py")):
                if sub.name != "__init__.py" and m:  # the top package's modules are in the README
                    assert f"``{sub.stem}``" in doc, f"{path}: the docstring does not name ``{sub.stem}``"
