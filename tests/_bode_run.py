"""The main job, run once per test session and shared by the test modules that look at its output.

``drivefreq bode --axis base --seed 3 --verbose`` is run in-process (stdout
and stderr captured) in a fresh temporary current directory, exactly as a
user runs it; :func:`default_run` returns its exit code, output and the
report's path. It takes several seconds, so it is cached.
"""

from __future__ import annotations

import atexit
import contextlib
import functools
import io
import os
import shutil
import tempfile
from pathlib import Path

ARGS = ("bode", "--axis", "base", "--seed", "3", "--verbose")


@functools.cache
def default_run() -> dict:
    from drivefreq.cli import main

    cwd = Path(tempfile.mkdtemp(prefix="drivefreq-bode-"))
    atexit.register(shutil.rmtree, cwd, True)
    old = os.getcwd()
    out, err = io.StringIO(), io.StringIO()
    os.chdir(cwd)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = main(list(ARGS))
    finally:
        os.chdir(old)
    return {
        "code": code,
        "out": out.getvalue(),
        "err": err.getvalue(),
        "cwd": cwd,
        "file": cwd / "drivefreq-base.html",
        "command": "drivefreq " + " ".join(ARGS),
    }
