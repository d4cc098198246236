"""Where the packaged resources (report templates) are found (private).

The templates live in the repository's top-level ``templates/`` folder. A
wheel ships them inside the package as ``drivefreq/templates`` (see
``[tool.setuptools.package-dir]`` in pyproject.toml); in a source checkout
(or an editable install) they are found next to the package.
"""

from __future__ import annotations

from pathlib import Path

from .errors import DrivefreqError

__all__: list[str] = []


def templates_dir() -> Path:
    """The directory holding the jinja2 templates."""
    here = Path(__file__).resolve().parent
    for candidate in (here / "templates", here.parent / "templates"):
        if (candidate / "base.html.j2").is_file():
            return candidate
    raise DrivefreqError(
        f"the report templates are missing: looked in {here / 'templates'} and "
        f"{here.parent / 'templates'} (a broken installation?)"
    )


def read_template(name: str) -> str:
    """The text of one template file."""
    path = templates_dir() / name
    try:
        return path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise DrivefreqError(f"template {name!r} is missing from {path.parent}") from None
