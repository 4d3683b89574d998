"""Which code made a file: the git commit of the checkout, whether watched code differed from it, the command.

Written beside committed data (``provenance.json``, one entry per file or folder), so that data made
by a controller or model that has changed since still names the code that made it.
"""

from __future__ import annotations

import json
import subprocess
from pathlib import Path


def git_state(root, watched: str) -> tuple[str | None, bool | None]:
    """(HEAD commit of the git checkout ``root``, whether ``watched`` (a path inside it) has uncommitted
    changes); (None, None) outside git."""
    def git(*args: str) -> str | None:
        run = subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True)
        return run.stdout.strip() if run.returncode == 0 else None

    commit = git("rev-parse", "HEAD")
    if commit is None:
        return None, None
    return commit, bool(git("status", "--porcelain", "--", watched))


def write_provenance(path, key: str, info: dict) -> None:
    """Sets entry ``key`` of the JSON file ``path`` (made if missing) to ``info``; other entries stay."""
    path = Path(path)
    entries = json.loads(path.read_text()) if path.exists() else {}
    entries[key] = info
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(entries, indent=1) + "\n")
