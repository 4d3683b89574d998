"""python -m legged_lab.list: the registered tasks and the robots."""

from __future__ import annotations

from legged_lab import registry
from legged_lab.robots import get_robot, robot_names


def main() -> int:
    print("tasks:")
    for name in registry.names():
        print(f"  {name:28s} {registry.get(name).description}")
    print("robots:")
    for name in robot_names():
        robot = get_robot(name)
        print(f"  {name:28s} {len(robot.joint_names)} joints, model {robot.model_package}/{robot.model_file}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
