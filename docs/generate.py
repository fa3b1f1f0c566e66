"""Rewrite the generated blocks of every docs page: `python docs/generate.py`.

`tests/docs/test_generated.py` fails when a page is not what this would write.
"""

from __future__ import annotations

import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent


def all_blocks() -> dict[str, str]:
    """Every generated block, by name: schemas and relations, and the CLI reference."""
    from cli.reference import cli_reference
    from ngsim_pipeline.docs_gen import generated_blocks

    return {**generated_blocks(), "cli": cli_reference()}


def main() -> int:
    """Fill every page's blocks; print the pages that changed."""
    from ngsim_pipeline.docs_gen import fill

    blocks = all_blocks()
    for page in sorted(DOCS.glob("*.md")):
        text = page.read_text(encoding="utf-8")
        new = fill(text, blocks)
        if new != text:
            page.write_text(new, encoding="utf-8")
            print(f"rewrote {page.relative_to(DOCS.parent)}")
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(DOCS.parent))
    sys.exit(main())
