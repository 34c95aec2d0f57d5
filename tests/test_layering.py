"""The layering of the product packages, read from their imports with ``ast``.

- flexsim imports nothing of fembs_py but its SID contract (``fembs_py.sid``) and the shared
  helpers of files (``fembs_py.files``) and of a process's exit (``fembs_py.process_exit``):
  it must run from a SID file alone;
- fembs_py never imports flexsim (the preprocessor knows no simulator);
- no two modules import each other (directly or around a longer loop).

Every import statement counts, also those inside functions (a lazy import is still a
dependency); only ``if TYPE_CHECKING:`` blocks are left out (typing, never run).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("fembs_py", "flexsim", "cli")
FLEXSIM_MAY_USE = ("fembs_py.sid", "fembs_py.files", "fembs_py.process_exit")


def _modules() -> dict[str, Path]:
    out = {}
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = path
    return out


MODULES = _modules()


def _is_package(name: str) -> bool:
    return MODULES.get(name, Path()).name == "__init__.py"


def _type_checking_only(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or \
        (isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _imported(name: str, tree: ast.AST) -> set[str]:
    """The product modules that module ``name`` imports."""
    package = name if _is_package(name) else name.rpartition(".")[0]
    found: set[str] = set()

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.If) and _type_checking_only(node):
            for child in node.orelse:
                visit(child)
            return
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                stem = ".".join(base + ([node.module] if node.module else []))
            else:
                stem = node.module or ""
            # "from pkg import sub" imports the submodule sub; "from mod import name" the module
            targets = [f"{stem}.{a.name}" if f"{stem}.{a.name}" in MODULES else stem for a in node.names]
        else:
            targets = []
        for t in targets:
            while t and t not in MODULES:  # "import a.b.c" of a name inside a module
                t = t.rpartition(".")[0]
            if t and t != name:
                found.add(t)
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(tree)
    return found


GRAPH = {name: _imported(name, ast.parse(path.read_text(encoding="utf-8"), str(path)))
         for name, path in MODULES.items()}


def test_the_graph_is_read():
    # the test cannot pass by reading nothing: known imports are found
    assert "flexsim.joint_types" in GRAPH["flexsim.mbs.joints"]
    assert "fembs_py.fe.elements" in GRAPH["fembs_py.geometric.kernel"]
    assert "fembs_py.sid.model" in GRAPH["flexsim.mbs.bodies"]
    assert "fembs_py.files" in GRAPH["flexsim.plot"]  # an import inside a function counts
    assert "flexsim.mbs.system" not in GRAPH["flexsim.mbs.evaluation"]  # TYPE_CHECKING only


def test_flexsim_uses_only_the_sid_contract_and_the_file_helper():
    bad = sorted(f"{m} -> {t}" for m, ts in GRAPH.items() if m.split(".")[0] == "flexsim"
                 for t in ts if t.split(".")[0] == "fembs_py"
                 and not any(t == a or t.startswith(a + ".") for a in FLEXSIM_MAY_USE))
    assert not bad, "flexsim imports fembs_py beyond its SID contract: " + ", ".join(bad)


def test_fembs_py_never_imports_flexsim():
    bad = sorted(f"{m} -> {t}" for m, ts in GRAPH.items() if m.split(".")[0] == "fembs_py"
                 for t in ts if t.split(".")[0] == "flexsim")
    assert not bad, "fembs_py imports flexsim: " + ", ".join(bad)


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def strong(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                strong(w)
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

    for v in sorted(graph):
        if v not in index:
            strong(v)
    return out


def test_no_modules_import_each_other():
    # A package's __init__ that hands on its submodules' names is the package's face, not a
    # module of its own: an import of the package by one of its submodules goes to the names.
    graph = {m: {t for t in ts if not (_is_package(t) and m.startswith(t + "."))} for m, ts in GRAPH.items()}
    assert _cycles(graph) == []


def test_the_cycle_check_finds_a_loop():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


@pytest.mark.parametrize("module", ["flexsim.joint_types", "fembs_py.files"])
def test_shared_records_import_nothing_heavy(module):
    # the joint records and the file helper sit below everything else
    assert GRAPH[module] <= {"flexsim.errors", "flexsim"}
