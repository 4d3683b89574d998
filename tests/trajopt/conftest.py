"""Shared fixtures: one model, one built transcription and the solved plans, per test session."""

import pytest

from tools.trajopt.command import JumpCommand
from tools.trajopt.model import load
from tools.trajopt.solve import JumpSolver

EASY = JumpCommand(distance=0.35, yaw=0.0, height=0.0, jump=0.5, final_yaw=0.0)
OBSTACLE = JumpCommand(distance=0.35, yaw=0.0, height=0.05, jump=0.75, final_yaw=0.0)


@pytest.fixture(scope="session")
def cheetah():
    return load("mini_cheetah")


@pytest.fixture(scope="session")
def solver(cheetah):
    return JumpSolver(cheetah)


@pytest.fixture(scope="session")
def easy_plan(solver):
    return solver.solve(EASY)


@pytest.fixture(scope="session")
def obstacle_plan(solver):
    return solver.solve(OBSTACLE)
