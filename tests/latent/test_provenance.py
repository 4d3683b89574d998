"""tools.latent.provenance names the code that made a file; the committed data name theirs."""

import json
import re
import subprocess
from pathlib import Path

from tools.latent import git_state, write_provenance

ROOT = Path(__file__).resolve().parents[2]


def test_git_state_names_the_commit_and_a_changed_generator(tmp_path):
    assert git_state(tmp_path, "tools/reference") == (None, None)
    generator = tmp_path / "tools" / "reference" / "mpc.py"
    generator.parent.mkdir(parents=True)
    generator.write_text("HORIZON = 10\n")
    git = ["git", "-C", str(tmp_path), "-c", "user.name=t", "-c", "user.email=t@t"]
    subprocess.run([*git, "init", "-q"], check=True)
    subprocess.run([*git, "add", "."], check=True)
    subprocess.run([*git, "commit", "-q", "-m", "generator"], check=True)
    head = subprocess.run([*git, "rev-parse", "HEAD"], check=True, capture_output=True, text=True).stdout.strip()
    assert git_state(tmp_path, "tools/reference") == (head, False)
    generator.write_text("HORIZON = 12\n")
    assert git_state(tmp_path, "tools/reference") == (head, True)
    assert git_state(tmp_path, "tools/latent") == (head, False)


def test_write_provenance_keeps_the_other_entries(tmp_path):
    path = tmp_path / "data" / "provenance.json"
    write_provenance(path, "train", {"command": "a"})
    write_provenance(path, "test", {"command": "b"})
    write_provenance(path, "train", {"command": "c"})
    assert json.loads(path.read_text()) == {"train": {"command": "c"}, "test": {"command": "b"}}


def test_the_task_data_name_their_commit_and_command():
    info = json.loads((ROOT / "tasks/latent_style/data/provenance.json").read_text())
    assert set(info) == {"style_go1.pt", "train"}
    for entry in info.values():
        assert re.fullmatch(r"[0-9a-f]{7,40}", entry["git_commit"]) and entry["command"].startswith("python ")
