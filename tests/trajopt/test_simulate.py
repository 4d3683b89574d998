"""The MuJoCo success check: a tracked plan lands in its zone; a plan that lands short is rejected."""

from tools.trajopt.command import JumpCommand
from tools.trajopt.simulate import rollout


def test_tracked_easy_jump_lands(cheetah, easy_plan):
    result, _ = rollout(cheetah, easy_plan.trajectory, easy_plan.command)
    assert result.success, result.summary()


def test_rejects_plan_that_lands_short(cheetah, easy_plan):
    # the 0.5 m plan judged against a 0.8 m command: it must land short of the zone
    long_cmd = JumpCommand(**{**easy_plan.command.as_dict(), "jump": 0.8})
    result, _ = rollout(cheetah, easy_plan.trajectory, long_cmd)
    assert not result.success
    assert any("short" in r for r in result.reasons), result.reasons


def test_rejects_plan_that_lands_long(cheetah, easy_plan):
    short_cmd = JumpCommand(**{**easy_plan.command.as_dict(), "jump": 0.3})
    result, _ = rollout(cheetah, easy_plan.trajectory, short_cmd)
    assert not result.success and any("long" in r for r in result.reasons), result.reasons
