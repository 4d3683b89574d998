"""tools.gpu: repacked bundles stay under the limit and hold the same wheels; the limit is what the
working tree, measured as the device counts it, leaves one call."""

import subprocess

import numpy as np
import pytest

from tools.gpu import CALL_LIMIT_BYTES, bundle_limit, rebundle, tree_bytes
from tools.gpu.__main__ import main


def _bundles(tmp_path):
    rng = np.random.default_rng(0)
    big = rng.bytes(900)
    small = {"a-1.0-py3-none-any.whl": rng.bytes(300), "b-1.0-py3-none-any.whl": rng.bytes(120)}
    (tmp_path / "b1").mkdir()
    (tmp_path / "b2").mkdir()
    (tmp_path / "b1/big-1.0-py3-none-any.whl.part.00").write_bytes(big[:500])
    (tmp_path / "b2/big-1.0-py3-none-any.whl.part.01").write_bytes(big[500:])
    (tmp_path / "b1/a-1.0-py3-none-any.whl").write_bytes(small["a-1.0-py3-none-any.whl"])
    (tmp_path / "b2/b-1.0-py3-none-any.whl").write_bytes(small["b-1.0-py3-none-any.whl"])
    return big, small


def test_rebundle_keeps_every_byte_under_the_limit(tmp_path):
    big, small = _bundles(tmp_path)
    loads = rebundle(tmp_path, max_bytes=350)
    bundles = sorted(tmp_path.glob("b*"), key=lambda p: int(p.name[1:]))
    assert [b.name for b in bundles] == [f"b{i + 1}" for i in range(len(bundles))]
    assert loads == [sum(f.stat().st_size for f in b.iterdir()) for b in bundles]
    assert all(used <= 350 for used in loads)
    assert len(bundles) == 4  # 1320 bytes in bundles of 350
    for name, data in small.items():
        assert next(tmp_path.glob(f"b*/{name}")).read_bytes() == data
    parts = sorted(tmp_path.glob("b*/big-1.0-py3-none-any.whl.part.*"), key=lambda p: p.name)
    assert b"".join(p.read_bytes() for p in parts) == big


def test_rebundle_refuses_a_wheel_larger_than_a_bundle(tmp_path, capsys):
    (tmp_path / "b1").mkdir()
    (tmp_path / "b1/a-1.0-py3-none-any.whl").write_bytes(b"x" * 400)
    with pytest.raises(ValueError, match="a-1.0-py3-none-any.whl: 400 bytes"):
        rebundle(tmp_path, max_bytes=350)
    assert main(["rebundle", f"root={tmp_path}", "max_bytes=350"]) == 2
    assert "a-1.0-py3-none-any.whl: 400 bytes" in capsys.readouterr().err
    assert (tmp_path / "b1/a-1.0-py3-none-any.whl").read_bytes() == b"x" * 400  # left as it was


def test_rebundle_cli_repacks_and_counts_the_bundles(tmp_path, capsys):
    _bundles(tmp_path)
    assert main(["rebundle", f"root={tmp_path}", "max_bytes=700"]) == 0
    assert capsys.readouterr().out.strip().endswith("2 bundles")  # 1320 bytes in bundles of 700
    assert main(["rebundle", f"root={tmp_path}", "size=1"]) == 2
    assert "unknown keys ['size']" in capsys.readouterr().err


def test_tree_bytes_is_the_tar_of_the_files_a_call_carries(tmp_path):
    git = lambda *a: subprocess.run(["git", *a], cwd=tmp_path, check=True, capture_output=True)
    git("init", "-q")
    (tmp_path / ".gitignore").write_text("ignored/\n")
    (tmp_path / "tracked.txt").write_bytes(b"t" * 1000)
    git("add", ".")
    (tmp_path / "untracked.txt").write_bytes(b"u" * 10)
    (tmp_path / "ignored").mkdir()
    (tmp_path / "ignored/big.bin").write_bytes(b"i" * 100_000)
    expected = subprocess.run("tar cf - $(git ls-files; git ls-files --others --exclude-standard) | wc -c",
                              shell=True, cwd=tmp_path, check=True, capture_output=True, text=True).stdout
    assert tree_bytes(tmp_path) == int(expected) < 100_000


def test_bundle_limit_is_what_the_tree_and_the_margin_leave():
    assert bundle_limit(20_000_000, margin=1_000_000) == CALL_LIMIT_BYTES - 21_000_000
    with pytest.raises(ValueError, match="leave no room"):
        bundle_limit(CALL_LIMIT_BYTES - 10, margin=10)
