"""No private name is imported across packages (an ``ast`` walk over drivefreq/).

Packages: each subpackage ``drivefreq.X`` (with everything below it) is one
package; the top-level core modules ``drivefreq/*.py`` form the package
``drivefreq``. A module may import

- a private name (``_x``, not a dunder) only from a module of its own package:
  ``measure`` must not import ``frf._frozen_mapping`` or ``measure.rig``'s
  helpers into ``analysis``;
- a private module only from inside the package that holds it: ``measure``
  may import ``measure._spectra``, ``analysis`` may not import
  ``models._base``. The core's private modules (``drivefreq._validate``,
  ``_files``, ``_pickle``, …) sit in the package that holds every other one:
  they are the distribution's shared internals, listed with the core in the
  layer rule, and every package may import them (but not their private names).
"""

from __future__ import annotations

import ast
from pathlib import Path

import drivefreq

ROOT = Path(drivefreq.__file__).resolve().parent


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _is_module(name: str) -> bool:
    """Whether the dotted *name* (``drivefreq....``) is a module or package of the source tree."""
    rel = Path(*name.split(".")[1:]) if "." in name else Path()
    return (ROOT / rel).with_suffix(".py").is_file() or (ROOT / rel / "__init__.py").is_file()


def _package(module: str) -> str:
    """``drivefreq.X`` for a module inside the subpackage X, else ``drivefreq`` (the core)."""
    parts = module.split(".")
    if len(parts) >= 2 and (ROOT / parts[1] / "__init__.py").is_file():
        return ".".join(parts[:2])
    return "drivefreq"


def _private(part: str) -> bool:
    return part.startswith("_") and not (part.startswith("__") and part.endswith("__"))


def _inside(module: str, package: str) -> bool:
    return module == package or module.startswith(package + ".")


def violations(source: str, module: str, *, is_package: bool = False) -> list[str]:
    """The private imports across packages in *source*, the text of *module*."""
    here = _package(module)
    base = module if is_package else module.rpartition(".")[0]
    found = []
    for node in ast.walk(ast.parse(source)):
        targets: list[tuple[str, str | None]] = []  # (module imported from, name imported or None)
        if isinstance(node, ast.Import):
            targets = [(alias.name, None) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            origin = node.module or ""
            if node.level:
                up = base.split(".")[: len(base.split(".")) - (node.level - 1)]
                origin = ".".join(up + ([node.module] if node.module else []))
            targets = [(origin, alias.name) for alias in node.names]
        for origin, name in targets:
            if origin != "drivefreq" and not origin.startswith("drivefreq."):
                continue
            full = origin if name is None else f"{origin}.{name}"
            modules = full if name is None or _is_module(full) else origin
            # a private module: private to the package it sits in, subpackages included
            parts = modules.split(".")
            for i, part in enumerate(parts):
                if _private(part) and not _inside(module, ".".join(parts[:i])):
                    found.append(f"{module}:{node.lineno} imports the private module {'.'.join(parts[: i + 1])}")
                    break
            # a private name: private to its module's package
            if name is not None and modules == origin and _private(name) and _package(origin) != here:
                found.append(f"{module}:{node.lineno} imports the private name {name} from {origin}")
    return found


def test_the_walk_finds_private_imports_across_packages():
    # the import lines this rule was written against (issue 15), and what stays allowed
    assert violations("from ..measure.rig import _sinc2\n", "drivefreq.analysis._engine") == [
        "drivefreq.analysis._engine:1 imports the private name _sinc2 from drivefreq.measure.rig"
    ]
    assert violations("from ..models._base import LinearModel\n", "drivefreq.analysis._engine") == [
        "drivefreq.analysis._engine:1 imports the private module drivefreq.models._base"
    ]
    assert violations("from ..frf import _frozen_mapping\n", "drivefreq.measure.recording") == [
        "drivefreq.measure.recording:1 imports the private name _frozen_mapping from drivefreq.frf"
    ]
    assert violations("import drivefreq.measure._spectra as s\n", "drivefreq.jobs.frf") == [
        "drivefreq.jobs.frf:1 imports the private module drivefreq.measure._spectra"
    ]
    assert (
        violations("from . import _spectra\nfrom ._spectra import averaged_spectra\n", "drivefreq.measure.estimate")
        == []
    )
    assert violations("from .plants import _Linear\n", "drivefreq.measure.rig") == []
    assert violations("from . import _validate as v\nfrom .frf import FRF\n", "drivefreq.lti") == []
    assert (
        violations("from .. import _validate as v\nfrom .._files import read_bytes\n", "drivefreq.measure.recording_io")
        == []
    )
    assert violations("from .._validate import _fmt_unit\n", "drivefreq.measure.rig") == [
        "drivefreq.measure.rig:1 imports the private name _fmt_unit from drivefreq._validate"
    ]
    assert violations("def f():\n    from ..measure import _spectra\n", "drivefreq.analysis.fitting") == [
        "drivefreq.analysis.fitting:2 imports the private module drivefreq.measure._spectra"
    ]
    assert violations("from .._version import __version__\n", "drivefreq.report.build") == []


def test_no_module_imports_a_private_name_of_another_package():
    found = []
    for path in sorted(ROOT.rglob("*.py")):
        found += violations(path.read_text(encoding="utf-8"), _module_name(path), is_package=path.name == "__init__.py")
    assert found == []
