"""The tools' key=value arguments: numbers come back typed, and a bad one names its key, the bound and the unit."""

import pytest

from legged_lab.utils.cli_args import check_creatable, key_values, number, refuse_to_replace


def test_key_values_splits_at_the_first_equals_sign():
    assert key_values(["out=a=b", " seed = 3"]) == {"out": "a=b", "seed": "3"}
    with pytest.raises(ValueError, match="expected key=value, got 'out'"):
        key_values(["out"])


def test_number_types_and_bounds():
    args = {"duration": "2.5", "seed": "7", "hold": "0"}
    assert number(args, "duration", 1.0, "s", lowest=0) == 2.5
    assert number(args, "seed", 0, integer=True) == 7 and isinstance(number(args, "seed", 0, integer=True), int)
    assert number(args, "hold", 1.0, "s", lowest=0, above=False) == 0.0
    assert number(args, "missing", 4, integer=True) == 4  # the default when the key is absent
    for raw, message in [("0", "duration: expected a number > 0 (s), got '0'"),
                         ("inf", "duration: expected a number > 0 (s), got 'inf'"),
                         ("nan", "duration: expected a number > 0 (s), got 'nan'"),
                         ("2s", "duration: expected a number > 0 (s), got '2s'")]:
        with pytest.raises(ValueError) as e:
            number({"duration": raw}, "duration", 1.0, "s", lowest=0)
        assert str(e.value) == message
    with pytest.raises(ValueError, match=r"hold: expected a number >= 0 \(s\), got '-0.1'"):
        number({"hold": "-0.1"}, "hold", 1.0, "s", lowest=0, above=False)
    with pytest.raises(ValueError, match="seed: expected an integer, got '1.5'"):
        number({"seed": "1.5"}, "seed", 0, integer=True)
    assert number({"share": "1"}, "share", 0.5, lowest=0, above=False, highest=1) == 1.0
    with pytest.raises(ValueError, match=r"^share: expected a number >= 0 and <= 1, got '1.5'$"):
        number({"share": "1.5"}, "share", 0.5, lowest=0, above=False, highest=1)


def test_refuse_to_replace_keeps_what_exists_unless_told(tmp_path):
    mine = tmp_path / "mine.npz"
    mine.write_bytes(b"data")
    refuse_to_replace([tmp_path / "new.npz"], {})  # nothing there yet: no objection
    refuse_to_replace([mine], {"overwrite": "1"})
    with pytest.raises(ValueError, match=r"out: .*mine.npz already exists; give another out= or overwrite=1"):
        refuse_to_replace([mine, tmp_path / "new.json"], {})
    with pytest.raises(ValueError, match="overwrite: expected 0 or 1, got 'please'"):
        refuse_to_replace([mine], {"overwrite": "please"})


def test_check_creatable_refuses_paths_that_cannot_be_written(tmp_path):
    kept = tmp_path / "kept.txt"
    kept.write_text("mine")
    check_creatable(tmp_path / "new" / "deeper" / "model.pt", "out")  # made later, under a writable folder
    check_creatable(tmp_path / "new_folder", "--out", folder=True)
    check_creatable(tmp_path, "--out", folder=True)
    with pytest.raises(ValueError, match=r"^--out: .*kept.txt' is a file; expected a folder"):
        check_creatable(kept, "--out", folder=True)
    with pytest.raises(ValueError, match=r"^out: .*is a folder; expected a file"):
        check_creatable(tmp_path, "out")
    with pytest.raises(ValueError, match=r"^out: .*kept.txt' is a file, so .*model.pt' cannot be created"):
        refuse_to_replace([str(kept / "model.pt")], {"overwrite": "1"})
    assert kept.read_text() == "mine" and not (tmp_path / "new").exists()  # nothing made or replaced
