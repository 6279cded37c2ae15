"""Provenance stamp carried by every output: seedcal version, configuration hash, random seed."""
from __future__ import annotations

import functools
import hashlib
import json
import subprocess
from pathlib import Path
from typing import Any

from seedcal import __version__
from seedcal.jsonio import to_jsonable


def config_hash(config: Any) -> str:
    """SHA-256 (first 16 hex digits) of the canonical JSON of `config`.

    Keys are sorted and floats written by `repr`, so the same configuration gives the same
    hash on every machine and in every session.
    """
    text = json.dumps(to_jsonable(config), sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]


def stamp(config: Any = None, seed: int | None = None) -> dict:
    """The provenance block written into JSON outputs, sidecars, reports and campaign stores."""
    return {
        "seedcal_version": __version__,
        "config_hash": config_hash(config if config is not None else {}),
        "seed": None if seed is None else int(seed),
    }


@functools.lru_cache(maxsize=None)
def source_commit() -> str | None:
    """The git commit of the seedcal source that is running, with ``+dirty`` where its tracked
    files differ from that commit; None outside a git checkout of seedcal (an installed wheel,
    or no git). A long run resumed across code changes records it per part (`simulate_drum`),
    since the version number alone does not change between commits."""
    root = Path(__file__).resolve().parents[1]
    def git(*args):
        out = subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True, timeout=20)
        return out.stdout.strip() if out.returncode == 0 else None
    try:
        top = git("rev-parse", "--show-toplevel")
        # (an enclosing repository that is not seedcal's, e.g. a site-packages inside one, is not it)
        if top is None or Path(top).resolve() != root:
            return None
        head = git("rev-parse", "HEAD")
        if head is None:
            return None
        dirty = git("status", "--porcelain", "--untracked-files=no")
        return head + ("+dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return None
