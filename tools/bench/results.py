"""Speed results as records: one ``legged_lab.bench`` output as a row with its provenance, rows
merged into an experiment's list, mjlab's figure against ours, and one section of a results file."""

from __future__ import annotations

import datetime
import json
import subprocess
from pathlib import Path

# settings that make a row a different measurement (beside task, worlds, device, layout and compile)
SETTING_PREFIXES = ("env.scene.",)


def git_commit(repo: str | Path = ".") -> str:
    """The short hash of ``repo``'s HEAD, with ``+changes`` when its tracked files differ from it."""
    head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=repo, check=True, capture_output=True,
                          text=True).stdout.strip()
    dirty = subprocess.run(["git", "diff", "--quiet", "HEAD"], cwd=repo).returncode != 0
    return head + ("+changes" if dirty else "")


def file_date(path: str | Path) -> str:
    """``path``'s modification date, UTC, as YYYY-MM-DD (an unpacked result keeps the GPU machine's)."""
    return datetime.datetime.fromtimestamp(Path(path).stat().st_mtime, datetime.timezone.utc).date().isoformat()


def torch_compile_label(result: dict) -> str:
    """Which step parts torch.compile fused: ``all``, ``none`` or the parts' names. Outputs without
    ``step_compiled`` tell it by the command's ``env.compile_step=true``."""
    from legged_lab.sim.capture import COMPILED_PARTS

    compiled = result.get("step_compiled")
    if compiled is None:
        return "all" if "env.compile_step=true" in result["command"] else "none"
    return {0: "none", len(COMPILED_PARTS): "all"}.get(len(compiled), ",".join(compiled))


def step_layout(result: dict) -> str:
    """``whole`` or ``split`` (the captured step's graphs), else ``eager``."""
    return (result.get("capture_mode") or "captured") if result["step_captured"] else "eager"


def settings(command: str) -> list[str]:
    """The ``key=value`` arguments of ``command`` that change the measured physics (``env.scene.*``)."""
    return sorted(a for a in command.split() if a.startswith(SETTING_PREFIXES))


def bench_row(result: dict, commit: str, date: str) -> dict:
    """One ``legged_lab.bench`` output (its JSON as a dict) as a results row: the figures as they
    are, labelled by step layout, torch.compile and settings, with a ``provenance`` of commit,
    date, device and command."""
    figures = {k: v for k, v in result.items() if k not in ("command", "versions")}
    device = result.get("gpu") or f"cpu ({result.get('cpu', '')}, {result.get('cpu_count')} cores)"
    return {"step": step_layout(result), "torch_compile": torch_compile_label(result),
            "settings": settings(result["command"]), **figures,
            "provenance": {"commit": commit, "date": date, "device": device, "command": result["command"],
                           "versions": result.get("versions", {})}}


def row_key(row: dict) -> tuple:
    return (row["provenance"]["device"], row["task"], row["num_envs"], row["step"], row["torch_compile"],
            tuple(row["settings"]))


def merge_rows(old: list[dict], new: list[dict]) -> list[dict]:
    """``old`` with each row that ``new`` measures again replaced in place, and the rest of ``new``
    appended in its order (same device, task, worlds, layout, compile and settings: the same row)."""
    fresh = {row_key(r): r for r in new}
    merged = [fresh.pop(row_key(r), r) for r in old]
    return merged + [r for r in new if row_key(r) in fresh]


def mjlab_comparison(mjlab: dict, ours: dict, commit: str, date: str) -> dict:
    """mjlab's env-steps/s (``experiments/bench/mjlab_bench.py``'s output) beside ours
    (``legged_lab.bench``'s output, run right after it on the same machine)."""
    return {"task": mjlab["task"], "num_envs": mjlab["num_envs"], "decimation": mjlab["decimation"],
            "physics_timestep_s": mjlab["physics_timestep_s"],
            "mjlab_env_steps_per_s": mjlab["mjlab_env_steps_per_s"], "mjlab_repeats": mjlab["repeats"],
            "ours_task": ours["task"], "ours_env_steps_per_s": ours["env_steps_per_s"],
            "ours_over_mjlab_env_steps": ours["env_steps_per_s"] / mjlab["mjlab_env_steps_per_s"],
            "provenance": {"commit": commit, "date": date, "device": mjlab["gpu"] or mjlab["device"],
                           "command": mjlab["command"], "ours_command": ours["command"],
                           "versions": mjlab["versions"], "ours_versions": ours.get("versions", {})}}


def update_section(path: str | Path, name: str, value) -> dict:
    """Set ``name`` in the JSON object at ``path`` (created if absent), keeping the other sections
    and their order; returns the whole object."""
    path = Path(path)
    doc = json.loads(path.read_text()) if path.exists() else {}
    doc[name] = value
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(doc, indent=1) + "\n")
    return doc
