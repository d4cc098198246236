"""A small HTML structure checker for the report tests (stdlib html.parser only)."""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from html.parser import HTMLParser

_URL = re.compile(r"(?i)\b(?:https?|ftp|file|data|javascript):|//[a-z0-9.-]+\.[a-z]{2,}")


@dataclass
class Structure:
    sections: list[str] = field(default_factory=list)
    figures: dict[str, int] = field(default_factory=dict)  # figure id -> number of <svg> inside
    svg_total: int = 0
    svg_outside_figures: int = 0
    ids: list[str] = field(default_factory=list)
    references: list[str] = field(default_factory=list)  # href/src/... values and css url()/@import
    scripts: int = 0
    text: list[str] = field(default_factory=list)
    tags: list[str] = field(default_factory=list)

    def external_references(self) -> list[str]:
        """References that leave the document (anything but '#fragment')."""
        return [r for r in self.references if not r.startswith("#")]

    @property
    def all_text(self) -> str:
        return " ".join(self.text)


class _Parser(HTMLParser):
    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.s = Structure()
        self._figure: str | None = None
        self._in_style = False
        self._in_script = False

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        self.s.tags.append(tag)
        if "id" in a:
            self.s.ids.append(a["id"])
        for key, value in attrs:
            if value is None:
                continue
            if key in ("href", "src", "xlink:href", "action", "srcset", "poster", "data", "formaction"):
                self.s.references.append(value)
            if key == "style":
                self.s.references += re.findall(r"url\(([^)]*)\)", value)
        if tag == "section":
            self.s.sections.append(a.get("id", ""))
        elif tag == "figure":
            self._figure = a.get("id", "")
            self.s.figures[self._figure] = 0
        elif tag == "svg":
            self.s.svg_total += 1
            if self._figure is None:
                self.s.svg_outside_figures += 1
            else:
                self.s.figures[self._figure] += 1
        elif tag == "style":
            self._in_style = True
        elif tag == "script":
            self.s.scripts += 1
            self._in_script = True

    def handle_endtag(self, tag):
        if tag == "figure":
            self._figure = None
        elif tag == "style":
            self._in_style = False
        elif tag == "script":
            self._in_script = False

    def handle_data(self, data):
        if self._in_style:
            self.s.references += [u.strip("'\" ") for u in re.findall(r"url\(([^)]*)\)", data)]
            self.s.references += re.findall(r"@import\s+([^;]+);", data)
        elif not self._in_script:
            self.s.text.append(data)


def parse(html: str) -> Structure:
    p = _Parser()
    p.feed(html)
    p.close()
    return p.s


def urls_anywhere(html: str) -> list[str]:
    """Every URL-looking substring of the raw document (scheme: or //host.tld)."""
    return _URL.findall(html)
