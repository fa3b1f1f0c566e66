"""The docs pages as the tests read them: their code blocks and the `ngsim` commands in them."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"
_FENCE = re.compile(r"^```(\w*)\n(.*?)^```", re.S | re.M)


def pages() -> list[Path]:
    """README.md and every page of docs/."""
    return [ROOT / "README.md", *sorted(DOCS.glob("*.md"))]


def blocks(page: Path, *languages: str) -> list[str]:
    """The fenced code blocks of a page in the given languages, in order."""
    text = page.read_text(encoding="utf-8")
    return [body for lang, body in _FENCE.findall(text) if lang in languages]


def section(page: Path, title: str) -> str:
    """The text of one `## title` section of a page (up to the next `## `)."""
    text = page.read_text(encoding="utf-8")
    return text.split(f"\n## {title}\n", 1)[1].split("\n## ", 1)[0]


def command_lines(block: str, console: bool) -> list[str]:
    """The shell lines of a block: `$ `-prompted lines of a console block, every line of bash."""
    lines = []
    for line in block.splitlines():
        if console:
            if line.startswith("$ "):
                lines.append(line[2:])
        elif line.strip() and not line.lstrip().startswith("#"):
            lines.append(line)
    return lines


def ngsim_commands(line: str) -> list[list[str]]:
    """Each `ngsim ...` command of one shell line, as argv (after `ngsim`), comments dropped."""
    words = shlex.split(line, comments=True)
    commands, current = [], None
    for word in words:
        if word in ("&&", ";", "|", ">", "do", "done") or word.endswith(";"):
            if current is not None and word.endswith(";") and word not in (";",):
                current.append(word[:-1])
            if current is not None:
                commands.append(current)
            current = None
            if word == ">":
                current = None
            continue
        if current is None:
            if word == "ngsim":
                current = []
            continue
        current.append(word)
    if current is not None:
        commands.append(current)
    return commands


def shown_commands() -> list[tuple[str, list[str]]]:
    """Every `ngsim` command the README and the docs show: (page name, argv)."""
    found = []
    for page in pages():
        for lang in ("bash", "console"):
            for block in blocks(page, lang):
                for line in command_lines(block, console=lang == "console"):
                    found += [(page.name, argv) for argv in ngsim_commands(line)]
    return found
