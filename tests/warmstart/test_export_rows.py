"""Which kept jumps go into the task's library: seed order, or a share of obstacle jumps."""

import numpy as np
import pytest

from tools.warmstart.export import export, select_rows

SEEDS = np.array([7, 3, 5, 1, 9, 2, 8])
HEIGHTS = np.array([0.0, 0.05, 0.0, 0.0, 0.03, 0.0, 0.0])  # obstacle jumps: seeds 3 and 9


def test_seed_order_without_a_share():
    assert [SEEDS[i] for i in select_rows(SEEDS, HEIGHTS, 4)] == [1, 2, 3, 5]
    assert len(select_rows(SEEDS, HEIGHTS, None)) == len(SEEDS)


def test_obstacle_share_takes_the_rare_jumps_first():
    picked = [SEEDS[i] for i in select_rows(SEEDS, HEIGHTS, 4, obstacle_share=0.5)]
    assert picked == [1, 2, 3, 9]  # both obstacle jumps, then the first flat ones; in seed order
    # a share larger than the obstacle jumps there are: the rest of the slots go to flat jumps
    picked = [SEEDS[i] for i in select_rows(SEEDS, HEIGHTS, 5, obstacle_share=1.0)]
    assert picked == [1, 2, 3, 5, 9]


def test_bad_share_is_refused(tmp_path):
    with pytest.raises(ValueError, match="expected a share"):
        export(str(tmp_path), str(tmp_path / "lib.npz"), obstacle_share=2.0)
