"""The import graph of drivefreq, read from the source with ``ast``: no cycle, layers that point one way.

Every import counts, also one inside a function (a deferred import is still a
dependency; deferring it only hides a cycle from the interpreter) and one
under ``if TYPE_CHECKING:``. ``from PKG import NAME`` is an import of the
module ``PKG.NAME`` when that is a module, else of ``PKG``.

The layers (the README's module table, ``docs/architecture.md``)::

    cli → jobs → {report, analysis, design, fleet} → {models, nonlinear, measure} → core

where core is the top-level modules (quantities, errors, frf, lti, notation,
_validate, _files, …). An import may stay in its layer or go down, never up;
``report`` imports no other package of its layer, nor they it (a report
renders what a job hands it), and the packages of a layer import each other
without a cycle. ``drivefreq/__init__.py`` is the public facade above all of them
(importing it must stay light; see test_import.py) and ``__main__`` runs
the CLI.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[2] / "drivefreq"

#: rank of each layer; an import must not go to a higher rank
LAYERS = {
    "core": 0,
    "models": 1,
    "nonlinear": 1,
    "measure": 1,
    "analysis": 2,
    "design": 2,
    "fleet": 2,
    "report": 2,
    "jobs": 3,
    "cli": 4,
    "__main__": 5,
    "(facade)": 6,
}
#: what cli.py may import: the jobs, the errors, its version string
CLI_ALLOWED = {"drivefreq.jobs", "drivefreq.errors", "drivefreq._version"}


def _modules() -> dict[str, tuple[Path, bool]]:
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        if "__pycache__" in path.parts:
            continue
        parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
        is_package = parts[-1] == "__init__"
        out[".".join(parts[:-1] if is_package else parts)] = (path, is_package)
    return out


MODULES = _modules()


def _imports(name: str) -> set[str]:
    """The drivefreq modules that module *name* imports (anywhere in its body)."""
    path, is_package = MODULES[name]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), filename=str(path))):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.split(".")[0] == "drivefreq"}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = name.split(".") if is_package else name.split(".")[:-1]
                base = base[: len(base) - node.level + 1]
                prefix = ".".join(base + ([node.module] if node.module else []))
            else:
                prefix = node.module or ""
            if prefix.split(".")[0] != "drivefreq":
                continue
            for alias in node.names:
                sub = f"{prefix}.{alias.name}"
                found.add(sub if sub in MODULES else prefix)
    found.discard(name)
    return found


GRAPH = {name: _imports(name) for name in MODULES}


def _package(module: str) -> str:
    """The package a module belongs to: ``models``, …; ``core`` for a top-level module."""
    parts = module.split(".")
    if len(parts) == 1:
        return "(facade)"
    if parts[1] in LAYERS:
        return parts[1]
    return parts[1] if (PACKAGE / parts[1]).is_dir() else "core"


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle of *graph* (as a path that ends where it starts), or None."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                return stack[stack.index(nxt) :] + [nxt]
            if nxt not in state and (found := visit(nxt)) is not None:
                return found
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state and (found := visit(node)) is not None:
            return found
    return None


def test_the_graph_reader_sees_what_the_source_says():
    # known edges of the tree, one of each import form: relative module, relative name, deferred import
    assert "drivefreq.errors" in GRAPH["drivefreq._validate"]  # from .errors import ...
    assert "drivefreq._validate" in GRAPH["drivefreq.measure.pipeline"]  # from .. import _validate as v
    assert "drivefreq.report" in GRAPH["drivefreq.jobs.bode"]  # from .. import report (in a function)
    assert "drivefreq.jobs" in GRAPH["drivefreq.cli"]  # from . import jobs
    assert {"a", "b"} <= set(_cycle({"a": {"b"}, "b": {"c", "a"}, "c": set()}) or [])
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": set()}) is None


def test_no_module_imports_itself_back_through_others():
    cycle = _cycle(GRAPH)
    assert cycle is None, "import cycle: " + " → ".join(cycle or [])


def test_the_packages_of_a_layer_import_each_other_without_a_cycle():
    packages: dict[str, set[str]] = {}
    for module, targets in GRAPH.items():
        a = _package(module)
        packages.setdefault(a, set()).update(b for b in map(_package, targets) if b != a)
    cycle = _cycle(packages)
    assert cycle is None, "package cycle: " + " → ".join(cycle or [])


@pytest.mark.parametrize("module", sorted(m for m in MODULES if _package(m) != "(facade)"))
def test_imports_never_run_up_the_layers(module):
    here = _package(module)
    assert here in LAYERS, f"package {here!r} has no layer here (and in docs/architecture.md)"
    up = sorted(t for t in GRAPH[module] if LAYERS[_package(t)] > LAYERS[here])
    assert not up, f"{module} ({here}) imports a higher layer: {', '.join(up)}"


def test_report_and_the_other_packages_of_its_layer_do_not_import_each_other():
    siblings = {p for p, rank in LAYERS.items() if rank == LAYERS["report"] and p != "report"}
    bad = sorted(
        f"{m} → {t}"
        for m, ts in GRAPH.items()
        for t in ts
        if {_package(m), _package(t)} & {"report"} and {_package(m), _package(t)} & siblings
    )
    assert not bad, "; ".join(bad)


def test_the_cli_imports_only_the_jobs_the_errors_and_its_version():
    assert GRAPH["drivefreq.cli"] <= CLI_ALLOWED, sorted(GRAPH["drivefreq.cli"] - CLI_ALLOWED)
    tree = ast.parse(MODULES["drivefreq.cli"][0].read_text(encoding="utf-8"))
    outside = {a.name.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    outside |= {
        n.module.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and not n.level and n.module
    }
    # besides drivefreq: click and the standard library (no numpy, no plotting: the jobs do the work)
    assert outside - {"__future__", "click"} <= {
        "collections",
        "os",
        "pathlib",
        "re",
        "shlex",
        "sys",
        "time",
        "traceback",
        "typing",
        "webbrowser",
    }, sorted(outside)
