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
