"""Crash-safe file replacement: a reader sees the old content or the new, never half of one."""
from __future__ import annotations

import os
from pathlib import Path


def replace_atomic(path, write) -> None:
    """`write(tmp)` writes the new content to a temporary path beside `path`; it is fsynced and
    renamed over `path` (a crash leaves the old file, or the whole new one)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f"{path.name}.tmp{os.getpid()}{path.suffix}")
    try:
        write(tmp)
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def write_text_atomic(path, text: str) -> None:
    """Write `text` over `path` atomically."""
    replace_atomic(path, lambda tmp: Path(tmp).write_text(text))
