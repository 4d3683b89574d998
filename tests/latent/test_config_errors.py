"""A latent-model config with a wrong type or an out-of-range value stops with the key, before training."""

import pytest

from tools.latent.__main__ import main
from tools.latent.config import make_config


@pytest.mark.parametrize(("override", "message"), [
    ({"steps": -5}, "steps: expected a value > 0, got -5"),
    ({"steps": 2.5}, "steps: expected an integer, got 2.5"),
    ({"lr": "abc"}, "lr: expected a finite number, got 'abc'"),
    ({"beta": float("nan")}, "beta: expected a finite number, got nan"),
    ({"window": 0}, "window: expected a value > 0, got 0"),
    ({"entropy_weight": -0.1}, "entropy_weight: expected a value >= 0, got -0.1"),
    ({"val_frac": 1.5}, "val_frac: expected a fraction in [0, 1), got 1.5"),
    ({"hard": "maybe"}, "hard: expected true or false, got 'maybe'"),
    ({"feature_weights": "foot_contact=0"}, "feature_weights: expected NAME=WEIGHT with a weight > 0 "
                                            "(comma-separated), got 'foot_contact=0'"),
    ({"feature_weights": "foot_contact"}, "feature_weights: expected NAME=WEIGHT with a weight > 0 "
                                          "(comma-separated), got 'foot_contact'"),
])
def test_make_config_names_the_bad_key(override, message):
    with pytest.raises(ValueError) as e:
        make_config({"model": "vae", **override})
    assert str(e.value) == message


def test_make_config_keeps_good_values_typed():
    cfg = make_config({"model": "vqvae", "steps": 10.0, "lr": 3e-4, "hard": "false", "threads": 0})
    assert cfg["steps"] == 10 and isinstance(cfg["steps"], int)
    assert cfg["lr"] == 3e-4 and cfg["hard"] is False and cfg["threads"] == 0


def test_cli_stops_before_writing(tmp_path, capsys):
    assert main(["train", "model=vae", "data=toy", f"out={tmp_path / 'run'}", "steps=-5"]) == 2
    assert "error: steps: expected a value > 0, got -5" in capsys.readouterr().err
    assert not (tmp_path / "run").exists()
    assert main(["toy", f"out={tmp_path / 'toy.npz'}", "episodes=abc"]) == 2
    assert "error: episodes: expected an integer > 0, got 'abc'" in capsys.readouterr().err
