"""The documentation runs as written and matches the code.

Code blocks in README.md and docs/*.md, by their info string:

- ``python``: executed, in order, one namespace per file, in a scratch folder
  that sees ``examples/`` as the repository root does;
- ``python norun``: compiled only (a whole main job; the same calls run in
  tests/jobs and tests/report);
- ``bash``: every ``drivefreq ...`` command (``\\`` continuations joined,
  comments dropped) runs in-process through the CLI in that folder and must
  exit 0; other lines (``pip``, ``python -m pytest``) are not run;
- ``console``, ``text``, ``toml`` and bare blocks: shown only (outputs, syntax
  sketches, commands too slow for the suite).

Besides: every option of every command is in docs/cli.md and none listed
there is gone; the top-level keys of the JSON schemas in docs/json.md are
those the commands print; the module tables of README.md and
docs/architecture.md name every package of the tree and nothing that is not
there; `.ci/run` runs the README's test command.
"""

from __future__ import annotations

import json
import os
import re
import shlex
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DOCS = sorted((ROOT / "docs").glob("*.md"))
KNOWN_INFO = {"python", "python norun", "bash", "console", "text", "toml", ""}
FENCE = re.compile(r"^```([^\n`]*)\n(.*?)^```", re.S | re.M)


def blocks(path: Path) -> list[tuple[str, str]]:
    """``(info string, body)`` of every fenced code block of *path*."""
    return [(m.group(1).strip(), m.group(2)) for m in FENCE.finditer(path.read_text(encoding="utf-8"))]


def commands(body: str) -> list[list[str]]:
    """The ``drivefreq`` commands of a bash block, as argument lists (without ``drivefreq``)."""
    out = []
    for line in body.replace("\\\n", " ").splitlines():
        words = shlex.split(line, comments=True)
        if words and words[0] == "drivefreq":
            out.append(words[1:])
    return out


def run_doc(path: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> tuple[dict, dict[str, str]]:
    """Run the blocks of *path*; returns the python namespace and each command's stdout."""
    from drivefreq.cli import main

    work = tmp_path / "work"
    work.mkdir()
    (work / "examples").symlink_to(ROOT / "examples")
    cwd = os.getcwd()
    os.chdir(work)
    ns: dict = {}
    outputs: dict[str, str] = {}
    try:
        for i, (info, body) in enumerate(blocks(path)):
            where = f"{path.name} block {i} ({info or 'bare'})"
            assert info in KNOWN_INFO, f"{where}: unknown info string (conventions in {__name__})"
            if info.startswith("python"):
                code = compile(body, where, "exec")
                if info == "python":
                    exec(code, ns)  # noqa: S102 - our own documentation
            elif info == "bash":
                for args in commands(body):
                    capsys.readouterr()
                    code = main(args)
                    out, err = capsys.readouterr()
                    assert code == 0, f"{where}: drivefreq {' '.join(args)} exited {code}: {err}"
                    outputs[" ".join(args)] = out
    finally:
        os.chdir(cwd)
    return ns, outputs


def test_readme_blocks_run_and_say_what_they_show(tmp_path, capsys):
    ns, outputs = run_doc(ROOT / "README.md", tmp_path, capsys)
    # the tour's comments
    assert str(ns["drive"].factored("motor-velocity", "current")) == "26.7[0.101,44.7]/((20.5)[0.29,60.4])"
    top = ns["top"]
    assert top.effect == "time-delay" and abs(top.parameters["delay_s"] - 0.002) < 1e-4  # "the hidden delay"
    assert not ns["before"].statistics.within_noise and ns["after"].statistics.within_noise
    assert ns["after"].statistics.chi2_per_line < 1.5 < ns["before"].statistics.chi2_per_line  # "falls to ≈ 1"
    # the command-line tour: its last command is a comparison's JSON, as docs/json.md gives it
    doc = json.loads(outputs["compare tour.csv --add time-delay --json"])
    assert doc["model"] == "two-inertia+time-delay" and doc["error"]["within_noise"]
    assert set(doc) == schema_keys("compare")


@pytest.mark.parametrize("path", DOCS, ids=[p.name for p in DOCS])
def test_docs_blocks_run(path, tmp_path, capsys):
    ns, _ = run_doc(path, tmp_path, capsys)
    if path.name == "user-guide.md":
        assert ns["arm"].mode_shapes()["sway"] > 1.6  # "{'sway': 1.61, ...}"
        top = ns["d"].suggestions[0]
        assert top.effect == "time-delay" and abs(top.parameters["delay_s"] - 0.002) < 1e-4  # "a hidden 2 ms delay"


def test_the_block_conventions_are_used():
    used = {info for path in [ROOT / "README.md", *DOCS] for info, _ in blocks(path)}
    assert {"python", "bash", "console"} <= used
    assert used <= KNOWN_INFO, used - KNOWN_INFO


def test_ci_runs_the_readme_test_command():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    command = "python -m pip install '.[test]' && python -m pytest -q"
    assert f"```bash\n{command}\n```" in readme
    assert "```bash\npython -m pip install . && drivefreq bode --axis base\n```" in readme
    ci = [
        line
        for line in (ROOT / ".ci" / "run").read_text(encoding="utf-8").splitlines()
        if line and not line.startswith("#") and not line.startswith(("set ", "cd "))
    ]
    assert ci == [command]


# --- docs/cli.md against the commands -----------------------------------------------------------


def cli_sections() -> dict[str, str]:
    text = (ROOT / "docs" / "cli.md").read_text(encoding="utf-8")
    parts = re.split(r"^## drivefreq (\S+)\n", text, flags=re.M)
    return {name: body.split("\n## ", 1)[0] for name, body in zip(parts[1::2], parts[2::2])}


def test_cli_reference_lists_every_option_of_every_command():
    from drivefreq.cli import cli

    sections = cli_sections()
    assert set(sections) == set(cli.commands), "one section per command"
    for name, cmd in cli.commands.items():
        rows = re.findall(r"^\| `([^`]+)` \|", sections[name], flags=re.M)
        listed = {w for row in rows for w in re.findall(r"(?<![\w-])--?\w[\w-]*", row)}
        for param in cmd.params:
            for opt in [*param.opts, *param.secondary_opts]:
                if opt.startswith("-"):
                    assert opt in listed, f"docs/cli.md: drivefreq {name} {opt} is not in its table"
        known = {o for p in cmd.params for o in [*p.opts, *p.secondary_opts]} | {"-h", "--help"}
        stale = listed - known
        assert not stale, f"docs/cli.md: drivefreq {name} lists options it does not have: {sorted(stale)}"


# --- docs/json.md against real outputs ----------------------------------------------------------


def schema_keys(command: str) -> set[str]:
    """Top-level keys of the schema block under ``## drivefreq COMMAND --json`` in docs/json.md."""
    text = (ROOT / "docs" / "json.md").read_text(encoding="utf-8")
    body = text.split(f"## drivefreq {command} --json\n", 1)[1]
    schema = FENCE.search(body).group(2)
    keys, depth = set(), 0
    for line in schema.splitlines():
        line = re.sub(r"\s#.*$", "", line)
        for m in re.finditer(r'"([\w/.-]+)"\s*(:?)|[{}\[\]]', line):
            tok = m.group(0)
            if tok in "{[":
                depth += 1
            elif tok in "}]":
                depth -= 1
            elif depth == 1 and m.group(2):
                keys.add(m.group(1))
    return keys


@pytest.mark.parametrize(
    "args, command",
    [
        (["model", "--axis", "base", "--json"], "model"),
        (["sidf", "--axis", "base", "--n-freq", "4", "--json"], "sidf"),
        (["loop", "--axis", "base", "--json"], "loop"),
    ],
)
def test_json_schemas_are_the_commands_outputs(run_cli, args, command):
    code, out, err = run_cli(*args)
    assert code == 0, err
    assert set(json.loads(out)) == schema_keys(command)


# --- module tables against the tree -------------------------------------------------------------


def tree() -> tuple[set[str], set[str]]:
    """Packages and public top-level modules of drivefreq/."""
    pkg = ROOT / "drivefreq"
    packages = {p.name for p in pkg.iterdir() if (p / "__init__.py").is_file()}
    modules = {p.stem for p in pkg.glob("*.py") if not p.stem.startswith("_")}
    return packages, modules


def test_readme_module_table_matches_the_tree():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    table = text.split("## What is in it", 1)[1].split("\n## ", 1)[0]
    named = set(re.findall(r"^\| `drivefreq\.(\w+)` \|", table, flags=re.M))
    packages, modules = tree()
    assert named - packages - modules == set(), "named in the README but not in drivefreq/"
    assert packages - named == set(), "packages of drivefreq/ missing from the README's table"


def test_architecture_names_every_package_and_only_those():
    text = (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8")
    owned = set(re.findall(r"^\*\*(\w+)/\*\*", text, flags=re.M))
    packages, modules = tree()
    assert owned == packages, owned ^ packages
    diagram = FENCE.search(text).group(2)
    for name in re.findall(r"\b([a-z_]+)/", diagram):
        assert name in packages, f"docs/architecture.md's diagram names {name}/"
    core = re.search(r"core: (.*)", diagram).group(1)
    for name in re.findall(r"[a-z_]+", core):
        assert (ROOT / "drivefreq" / f"{name}.py").is_file(), f"core module {name} not in drivefreq/"
