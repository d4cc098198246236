"""`import drivefreq` defines only: no matplotlib, click or python-control (its time is in tests/bench/bench_bode.py)."""

import json
import subprocess
import sys

HEAVY = ("matplotlib", "click", "control", "jinja2")


def _fresh_import(stmt: str) -> dict:
    code = (
        "import sys, time, json\n"
        "t = time.perf_counter()\n"
        f"{stmt}\n"
        "dt = time.perf_counter() - t\n"
        f"print(json.dumps({{'dt': dt, 'loaded': [m for m in {HEAVY!r} if m in sys.modules]}}))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return json.loads(out.stdout)


def test_import_drivefreq_does_not_import_plotting_cli_or_control():
    res = _fresh_import("import drivefreq")
    assert res["loaded"] == []


def test_public_modules_declare_all():
    import importlib
    import pkgutil

    import drivefreq

    for info in pkgutil.walk_packages(drivefreq.__path__, "drivefreq."):
        leaf = info.name.rsplit(".", 1)[-1]
        if leaf.startswith("_") or info.name in ("drivefreq.cli",):
            continue
        if "report" in info.name.split("."):
            continue  # imports matplotlib by design; checked by its own tests
        mod = importlib.import_module(info.name)
        assert isinstance(getattr(mod, "__all__", None), list), f"{info.name} has no literal __all__"
        for name in mod.__all__:
            assert hasattr(mod, name), f"{info.name}.__all__ names missing {name!r}"
