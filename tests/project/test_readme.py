"""The README's Python examples run as written (in a scratch directory) and give what they say.

The report-API block runs the whole main job twice over (about 12 s); it is
compiled here and its calls are exercised by test_report_job.py and the
examples' smoke tests.
"""

import os
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_readme_python_blocks_run(tmp_path, capsys):
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert len(blocks) >= 6
    work = tmp_path / "work"          # a scratch folder that sees examples/ as the repository root does
    work.mkdir()
    (work / "examples").symlink_to(ROOT / "examples")
    cwd = os.getcwd()
    os.chdir(work)
    try:
        ns: dict = {}
        for i, block in enumerate(blocks):
            code = compile(block, f"README.md python block {i}", "exec")
            if "bode_report(" in block:
                continue                    # compiled only (module docstring)
            exec(code, ns)  # noqa: S102 - our own documentation
    finally:
        os.chdir(cwd)
    out = capsys.readouterr().out
    # what the tour's comments say
    assert "26.7[0.101,44.7]/((20.5)[0.29,60.4])" in out
    assert ns["arm"].mode_shapes()["sway"] > 1.6
    top = ns["d"].suggestions[0]
    assert top.effect == "time-delay" and abs(top.parameters["delay_s"] - 0.002) < 1e-4   # "a hidden 2 ms delay"
