"""Fixtures shared by every test module."""

from __future__ import annotations

from collections.abc import Callable

import pytest


@pytest.fixture
def run_cli(capsys: pytest.CaptureFixture[str]) -> Callable[..., tuple[int, str, str]]:
    """Run ``drivefreq ARGS...`` in-process: ``run_cli(*args) -> (exit code, stdout, stderr)``.

    Arguments are turned into strings, so paths can be passed as they are.
    """
    from drivefreq.cli import main

    def run(*args: object) -> tuple[int, str, str]:
        code = main([str(a) for a in args])
        out, err = capsys.readouterr()
        return code, out, err

    return run
