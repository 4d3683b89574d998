"""tools.trajopt stops on a bad key or value before it builds the transcription, naming what was wrong."""

import pytest

from tools.trajopt.__main__ import main


@pytest.mark.parametrize(("argv", "message"), [
    (["distance=abc"], "error: distance: expected a number, got 'abc'"),
    (["distance=-5"], "error: jump command distance=-5.0 m outside [0.32, 0.45]"),
    (["robot=nope"], "error: robot: the jump model is set up for go1 and mini_cheetah, got 'nope'"),
    (["kp=-1"], "error: kp: expected a number > 0 (N m/rad), got '-1'"),
    (["colour=red"], "error: unknown keys ['colour']"),
    (["distance"], "error: expected key=value, got 'distance'"),
])
def test_bad_command_line_stops_with_the_key(argv, message, capsys):
    assert main(argv) == 2
    assert message in capsys.readouterr().err


def test_an_existing_plan_is_kept_and_checked_before_the_solve(tmp_path, capsys):
    mine = tmp_path / "plan.npz"
    mine.write_bytes(b"an earlier plan")
    for out in (mine, tmp_path / "plan"):  # np.savez would add the .npz and replace it
        assert main([f"out={out}"]) == 2
        assert "already exists; give another out= or overwrite=1" in capsys.readouterr().err
    assert main([f"out={mine / 'deeper.npz'}"]) == 2
    err = capsys.readouterr().err
    assert "error: out: " in err and "is a file, so" in err
    assert mine.read_bytes() == b"an earlier plan"
