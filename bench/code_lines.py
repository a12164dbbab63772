"""Lines of code of Python files: lines that hold a token other than a comment or a docstring
(blank lines, comments and docstrings left out), per file and in total.

Usage: python bench/code_lines.py FILE_OR_FOLDER...   (folders: every .py below them)
"""
from __future__ import annotations

import io
import sys
import tokenize
from pathlib import Path

LAYOUT = (tokenize.COMMENT, tokenize.NL, tokenize.NEWLINE, tokenize.INDENT, tokenize.DEDENT, tokenize.ENDMARKER)


def code_lines(source: str) -> int:
    toks = list(tokenize.generate_tokens(io.StringIO(source).readline))
    lines = set()
    for i, t in enumerate(toks):
        if t.type in LAYOUT or (t.type == tokenize.STRING and _docstring(toks, i)):
            continue
        lines.update(range(t.start[0], t.end[0] + 1))
    return len(lines)


def _docstring(toks, i) -> bool:
    """A string that is a statement of its own."""
    before = next((t for t in reversed(toks[:i]) if t.type not in (tokenize.NL, tokenize.COMMENT)), None)
    after = next((t for t in toks[i + 1:] if t.type not in (tokenize.NL, tokenize.COMMENT)), None)
    opens = before is None or before.type in (tokenize.NEWLINE, tokenize.INDENT, tokenize.DEDENT)
    return opens and (after is None or after.type in (tokenize.NEWLINE, tokenize.ENDMARKER))


def main(args) -> None:
    files = sorted(f for a in map(Path, args) for f in ([a] if a.is_file() else a.rglob("*.py")))
    total = 0
    for f in files:
        n = code_lines(f.read_text())
        total += n
        print(f"{n:6d} {f}")
    print(f"{total:6d} total")


if __name__ == "__main__":
    main(sys.argv[1:])
