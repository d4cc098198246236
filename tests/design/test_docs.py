"""The examples in the docstrings of drivefreq.design run and print what they say."""

from __future__ import annotations

import doctest
import importlib

import pytest

MODULES = ["drivefreq.design.controllers", "drivefreq.design.loop", "drivefreq.design.gains"]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    result = doctest.testmod(importlib.import_module(name), optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0 and result.failed == 0


def test_importing_the_design_package_does_not_import_python_control():
    import subprocess
    import sys

    code = "import sys, drivefreq.design; print('control' in sys.modules, 'matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["False", "False"]
