"""The LTL phase's checkpoint: the whole state after each generation, written atomically, so
the same command resumes an interrupted evolution and writes the same file."""

from __future__ import annotations

import json
import os
from pathlib import Path

from ..exitcodes import UserError
from .population import Population, Settings

CHECKPOINT_SUFFIX = ".checkpoint"
CHECKPOINT_VERSION = 2


def checkpoint_path(out: Path) -> Path:
    return out.with_name(out.name + CHECKPOINT_SUFFIX)


def save_checkpoint(path: Path, s: Settings, pops: list[Population]) -> None:
    """The whole state, written atomically (a crash mid-write leaves the previous one)."""
    data = {
        "version": CHECKPOINT_VERSION,
        "settings": s.as_dict(),
        "populations": [q.to_json() for q in pops],
    }
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", encoding="utf-8") as f:
        json.dump(data, f)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def load_checkpoint(path: Path, s: Settings) -> list[Population] | None:
    """The populations saved at ``path`` for these settings, or None if there is none."""
    if not path.exists():
        return None
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        if data.get("version") != CHECKPOINT_VERSION:
            raise UserError(
                f"{path}: checkpoint version {data.get('version')}, expected "
                f"{CHECKPOINT_VERSION}; delete it to start again"
            )
        # a checkpoint from before --start, --vary or --group
        saved = {"start": None, "vary": "all", "groups": [], **data["settings"]}
        if saved != s.as_dict():
            diff = ", ".join(
                f"{k} {saved.get(k)!r} (now {v!r})"
                for k, v in s.as_dict().items()
                if saved.get(k) != v
            )
            raise UserError(
                f"{path}: checkpoint of another evolution ({diff}); delete it or use its options"
            )
        return [Population.from_json(q) for q in data["populations"]]
    except (json.JSONDecodeError, KeyError, TypeError, ValueError) as e:
        if isinstance(e, UserError):
            raise
        raise UserError(f"{path}: not a readable checkpoint ({e}); delete it") from None
