"""tools.warmstart stops on a bad key, number or path before any work, with a message that names it."""

import pytest

from tools.warmstart.__main__ import main


@pytest.mark.parametrize(("argv", "message"), [
    (["train", "data=/no/such/dir", "out=NET.pt"], "data: /no/such/dir does not exist (expected a dataset folder"),
    (["evaluate", "net=/no/such.pt", "out=EVAL"], "net: /no/such.pt does not exist (expected a network"),
    (["generate", "out=GEN", "count=abc"], "count: expected an integer > 0, got 'abc'"),
    (["generate", "out=GEN", "workers=0"], "workers: expected an integer > 0, got '0'"),
    (["generate", "out=GEN", "first=-1"], "first: expected an integer >= 0, got '-1'"),
    (["generate", "out=GEN", "obstacle_fraction=2"], "obstacle_fraction: expected a number >= 0 and <= 1, got '2'"),
    (["generate", "out"], "expected key=value, got 'out'"),
    (["generate", "out=GEN", "colour=red"], "generate: unknown keys ['colour']"),
    (["train", "data=."], "train: missing ['out']"),
    (["train", "data=.", "out=NET.pt", "by_kind=maybe"], "by_kind: expected 0 or 1, got 'maybe'"),
])
def test_bad_input_stops_early_with_a_named_key(argv, message, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    assert message in capsys.readouterr().err
    assert not list(tmp_path.iterdir())  # nothing written


@pytest.mark.parametrize("cmd", ["train", "duals", "export"])
def test_one_file_outputs_are_kept_unless_overwrite(cmd, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "data").mkdir()
    (tmp_path / "mine.pt").write_bytes(b"someone's network")
    assert main([cmd, "data=data", "out=mine.pt"]) == 2
    assert "out: mine.pt already exists; give another out= or overwrite=1" in capsys.readouterr().err
    assert (tmp_path / "mine.pt").read_bytes() == b"someone's network"
    # With overwrite=1 the check passes and the command goes on to its data (here: none, so it stops there).
    assert main([cmd, "data=data", "out=mine.pt", "overwrite=1"]) == 2
    err = capsys.readouterr().err
    assert "already exists" not in err and "data" in err


@pytest.mark.parametrize("cmd", ["generate", "evaluate"])
def test_a_folder_output_under_a_file_stops_before_any_work(cmd, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "notes").write_text("mine")
    (tmp_path / "net.pt").write_bytes(b"")
    assert main([cmd, "out=notes/run", "net=net.pt"] if cmd == "evaluate" else [cmd, "out=notes/run"]) == 2
    assert "out: " in capsys.readouterr().err
    assert (tmp_path / "notes").read_text() == "mine"


@pytest.mark.parametrize("cmd", ["evaluate", "refine"])
def test_a_net_that_is_not_a_checkpoint_stops_before_the_workers(cmd, tmp_path, monkeypatch, capsys):
    """Read in the main process: in the solver workers it killed the pool (BrokenProcessPool)."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "net.pt").write_text("not a network")
    (tmp_path / "data").mkdir()
    argv = [cmd, "net=net.pt", "out=run"] + (["data=data"] if cmd == "refine" else [])
    assert main(argv) == 2
    assert "net: 'net.pt' is not a warm-start checkpoint (torch could not read it" in capsys.readouterr().err
    assert not (tmp_path / "run").exists()
