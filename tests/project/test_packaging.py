"""The wheel ships every package, py.typed, and the top-level templates/ as drivefreq/templates.

Builds the wheel from a copy of the source tree, checks its contents against
the source tree, installs it into an empty target directory and imports it
there in a clean interpreter (no .pth processing, so no editable install can
shadow it), then locates and reads the templates from the installed copy.
"""

import shutil
import site
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _source_packages() -> set[str]:
    pkgs = set()
    for init in (ROOT / "drivefreq").rglob("__init__.py"):
        if "__pycache__" in init.parts:
            continue
        pkgs.add(".".join(init.parent.relative_to(ROOT).parts))
    return pkgs


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    pytest.importorskip("setuptools")
    src = tmp_path_factory.mktemp("src")
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(ROOT / name, src / name)
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    shutil.copytree(ROOT / "drivefreq", src / "drivefreq", ignore=ignore)
    shutil.copytree(ROOT / "templates", src / "templates", ignore=ignore)
    out = tmp_path_factory.mktemp("dist")
    proc = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(out), str(src)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    wheels = list(out.glob("drivefreq-*.whl"))
    assert len(wheels) == 1
    return wheels[0]


def test_wheel_contains_every_package_and_the_templates(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    for pkg in _source_packages():
        assert f"{pkg.replace('.', '/')}/__init__.py" in names, (
            f"package {pkg} missing from the wheel (add it to [tool.setuptools] packages)"
        )
    assert "drivefreq/py.typed" in names, "drivefreq/py.typed (PEP 561) missing from the wheel"
    templates = [p.name for p in (ROOT / "templates").iterdir() if p.is_file()]
    assert templates
    for name in templates:
        assert f"drivefreq/templates/{name}" in names, f"template {name} missing from the wheel"


def test_installed_wheel_finds_its_templates(wheel, tmp_path):
    target = tmp_path / "site"
    proc = subprocess.run(
        [sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(target), str(wheel)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    # dependencies (numpy, ...) from this environment's site-packages, without
    # processing .pth files: an editable install of drivefreq cannot interfere
    deps = [p for p in site.getsitepackages() if Path(p).is_dir()]
    code = (
        "import sys; sys.path[:0] = sys.argv[1:]\n"
        "import drivefreq, drivefreq._resources as r\n"
        "print(drivefreq.__file__); print(r.templates_dir()); print(len(r.read_template('base.html.j2')))\n"
    )
    run = subprocess.run(
        [sys.executable, "-S", "-c", code, str(target), *deps],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=120,
    )
    assert run.returncode == 0, run.stderr
    module_file, tdir, size = run.stdout.split()
    assert Path(module_file).is_relative_to(target)
    assert Path(tdir) == target / "drivefreq" / "templates"
    assert int(size) == len((ROOT / "templates" / "base.html.j2").read_text(encoding="utf-8"))
