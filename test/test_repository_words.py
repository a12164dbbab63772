"""The repository speaks to its users: no word for a unit of someone's working time (WORD below,
meaningless to anyone outside) and no bare tracker number (the word "issue" followed by a number, with
or without "#") in any tracked file's text or path. History belongs in CHANGELOG.md and the git log.

Allowed tokens: none so far. A third-party name that contains the word (an API the code must call
by its name) would go in ALLOWED with the reason beside it.
"""
from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
WORD = re.compile("ses" + "sion", re.IGNORECASE)  # also inside a word or a path component (a folder name + 7)
ISSUE = re.compile(r"\bissues?\s*#?\s*\d+", re.IGNORECASE)  # the word, then a number, "#" or not
ALLOWED: dict[str, str] = {}  # exact token -> why it must stay


def _tracked() -> list[str]:
    try:
        out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True, timeout=60)
    except (OSError, subprocess.SubprocessError):
        pytest.skip("not a git checkout")
    return [p for p in out.stdout.decode().split("\0") if p]


def _hits(text: str) -> list[str]:
    found = []
    for rx in (WORD, ISSUE):
        for m in rx.finditer(text):
            token = re.search(r"[\w./#-]*" + re.escape(m.group(0)) + r"[\w./-]*",
                              text[max(0, m.start() - 60):m.end() + 60])
            token = token.group(0) if token else m.group(0)
            if token not in ALLOWED:
                found.append(m.group(0))
    return found


def test_the_patterns_catch_what_they_should():
    w, i = "ses" + "sion", "iss" + "ue"
    assert _hits(f"see {w} 7") and _hits(f"bench/results/large/{w}7b") and _hits(f"{w.title()}s")
    assert _hits(f"{i} 13 item 4") and _hits(f"{i.title()} #13") and _hits(f"{i}13")
    assert not _hits("the issue is the sample") and not _hits("the issue of timing, 13 of them")


def test_no_outsider_words_in_tracked_files():
    problems = []
    for rel in _tracked():
        if _hits(rel):
            problems.append(f"{rel}: in its path")
        path = ROOT / rel
        try:
            data = path.read_bytes()
        except OSError:  # listed but absent (a deletion not yet committed)
            continue
        if b"\0" in data[:8192]:
            continue  # binary
        text = data.decode("utf-8", errors="replace")
        for n, line in enumerate(text.splitlines(), 1):
            for hit in _hits(line):
                problems.append(f"{rel}:{n}: {hit!r}: {line.strip()[:120]}")
    assert not problems, "words for outsiders only (see this file's docstring):\n" + "\n".join(problems)
