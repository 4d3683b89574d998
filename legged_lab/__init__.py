"""legged_lab: learned legged-robot control on MuJoCo Warp and rsl-rl."""
