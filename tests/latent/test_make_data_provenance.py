"""experiments/latent/make_data.py names the code that made a dataset (provenance.json)."""

import json
import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_provenance_names_the_commit_and_a_changed_generator(experiment_script, tmp_path):
    make_data = experiment_script("experiments/latent/make_data.py")
    outside = make_data.provenance(tmp_path, ["--seed", "1"])
    assert outside == {"git_commit": None, "generator_changed_since_commit": None,
                       "command": "python experiments/latent/make_data.py --seed 1"}
    generator = tmp_path / "tools" / "reference" / "mpc.py"
    generator.parent.mkdir(parents=True)
    generator.write_text("HORIZON = 10\n")
    git = ["git", "-C", str(tmp_path), "-c", "user.name=t", "-c", "user.email=t@t"]
    subprocess.run([*git, "init", "-q"], check=True)
    subprocess.run([*git, "add", "."], check=True)
    subprocess.run([*git, "commit", "-q", "-m", "generator"], check=True)
    head = subprocess.run([*git, "rev-parse", "HEAD"], check=True, capture_output=True, text=True).stdout.strip()
    clean = make_data.provenance(tmp_path, [])
    assert clean["git_commit"] == head and clean["generator_changed_since_commit"] is False
    generator.write_text("HORIZON = 12\n")
    assert make_data.provenance(tmp_path, [])["generator_changed_since_commit"] is True


def test_the_committed_datasets_name_their_commit():
    for split in ("train", "test"):
        info = json.loads((ROOT / "experiments/latent/data" / split / "provenance.json").read_text())
        assert re.fullmatch(r"[0-9a-f]{7,40}", info["git_commit"]) and info["command"].startswith("python ")
