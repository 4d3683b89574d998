"""experiments/gpu/rebundle.py: repacked bundles stay under the limit and hold the same wheels."""

import numpy as np

SCRIPT = "experiments/gpu/rebundle.py"


def test_rebundle_keeps_every_byte_under_the_limit(tmp_path, experiment_script):
    rng = np.random.default_rng(0)
    big = rng.bytes(900)
    small = {"a-1.0-py3-none-any.whl": rng.bytes(300), "b-1.0-py3-none-any.whl": rng.bytes(120)}
    (tmp_path / "b1").mkdir()
    (tmp_path / "b2").mkdir()
    (tmp_path / "b1/big-1.0-py3-none-any.whl.part.00").write_bytes(big[:500])
    (tmp_path / "b2/big-1.0-py3-none-any.whl.part.01").write_bytes(big[500:])
    (tmp_path / "b1/a-1.0-py3-none-any.whl").write_bytes(small["a-1.0-py3-none-any.whl"])
    (tmp_path / "b2/b-1.0-py3-none-any.whl").write_bytes(small["b-1.0-py3-none-any.whl"])
    assert experiment_script(SCRIPT).main([str(tmp_path), "--max-bytes", "350"]) == 0
    bundles = sorted(tmp_path.glob("b*"), key=lambda p: int(p.name[1:]))
    assert [b.name for b in bundles] == [f"b{i + 1}" for i in range(len(bundles))]
    assert all(sum(f.stat().st_size for f in b.iterdir()) <= 350 for b in bundles)
    assert len(bundles) == 4  # 1320 bytes in bundles of 350
    for name, data in small.items():
        assert next(tmp_path.glob(f"b*/{name}")).read_bytes() == data
    parts = sorted(tmp_path.glob("b*/big-1.0-py3-none-any.whl.part.*"), key=lambda p: p.name)
    assert b"".join(p.read_bytes() for p in parts) == big


def test_rebundle_refuses_a_wheel_larger_than_a_bundle(tmp_path, capsys, experiment_script):
    (tmp_path / "b1").mkdir()
    (tmp_path / "b1/a-1.0-py3-none-any.whl").write_bytes(b"x" * 400)
    assert experiment_script(SCRIPT).main([str(tmp_path), "--max-bytes", "350"]) == 2
    assert "a-1.0-py3-none-any.whl: 400 bytes" in capsys.readouterr().err
    assert (tmp_path / "b1/a-1.0-py3-none-any.whl").read_bytes() == b"x" * 400  # left as it was
