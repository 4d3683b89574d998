import pytest
import torch

from legged_lab.config import ConfigError
from legged_lab.utils.torch_file import load_torch_file


def test_load_torch_file_round_trip_and_clear_errors(tmp_path):
    good = tmp_path / "state.pt"
    torch.save({"w": torch.arange(3.0)}, good)
    assert torch.equal(load_torch_file(good, "a state")["w"], torch.arange(3.0))
    (tmp_path / "notes.pt").write_text("plain text")
    with pytest.raises(ConfigError, match=r"^resume: '.*notes.pt' is not a state \(torch could not read it: "):
        load_torch_file(tmp_path / "notes.pt", "a state", "resume", ConfigError)
    good.write_bytes(good.read_bytes()[:40])  # truncated mid-file
    with pytest.raises(ValueError, match=r"state.pt' is not a state"):
        load_torch_file(good, "a state")
