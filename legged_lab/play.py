"""python -m legged_lab.play task=NAME checkpoint=PATH [video=out.mp4] [record=out.mcap] [key=value ...]

Rolls a policy out: a trained checkpoint (``checkpoint=.../model_N.pt``, or a run folder for its
last one), or ``policy=zero`` / ``policy=random``, which need none. ``video=`` renders world 0
headless (EGL, else OSMesa); ``record=`` writes world 0 as an MCAP recording in the format of
specs/recording.md, with joint states, IMU and base pose at the physics rate and the driver
commands at the control rate, each command stamped at the start of the physics step that first
applies it.

The recording is written in chunks of at most 0.5 s of simulated time, each flushed to the file:
a play killed with SIGKILL leaves the chunks before the kill, which ``read_recording(path,
recover=True)`` reads; SIGTERM and Ctrl-C close the file properly. A rollout that fails (the
policy returns NaN or inf actions, or anything raises) removes its partial recording and says so.
"""

from __future__ import annotations

import os
import signal
import sys
import threading

# MuJoCo picks its OpenGL backend when it is first imported, so choose headless EGL before that.
os.environ.setdefault("MUJOCO_GL", "egl")

from pathlib import Path

import numpy as np
import torch

from legged_lab.config import ConfigError
from legged_lab.runner import (
    RunCfg,
    check_checkpoint_fits,
    help_text,
    load_policy,
    load_run_cfg,
    make_env,
)
from legged_lab.utils.cli_args import check_creatable


def _policy(cfg: RunCfg, env):
    if cfg.policy == "zero":
        return lambda obs: torch.zeros(env.num_envs, env.num_actions, device=env.device)
    if cfg.policy == "random":
        gen = torch.Generator(device=env.device).manual_seed(cfg.seed)
        return lambda obs: torch.randn(env.num_envs, env.num_actions, device=env.device, generator=gen) * 0.5
    if not cfg.checkpoint:
        raise ConfigError("checkpoint: required unless policy=zero or policy=random")
    check_checkpoint_fits(cfg.checkpoint, env, cfg.task, "checkpoint")
    policy = load_policy(env, cfg, cfg.checkpoint)
    return lambda obs: policy(obs)


#: Simulated seconds per recording chunk: a killed play loses at most the chunk in progress.
RECORD_FLUSH_S = 0.5


class _Recorder:
    """Writes world 0 of the env to an MCAP recording."""

    def __init__(self, env, path: str, encoding: str):
        from legged_lab.io.recording import RecordingWriter
        from legged_lab.sim.scene import IMU_ACC, IMU_GYRO, IMU_QUAT

        m = env.mj_model
        self.env = env
        self.adr = {name: int(m.sensor_adr[m.sensor(name).id]) for name in (IMU_GYRO, IMU_ACC, IMU_QUAT)}
        self.writer = RecordingWriter(path, env.robot.name, "floating_base", env.joint_names, encoding=encoding,
                                      description=f"legged_lab.play task={env.cfg.robot.name}",
                                      flush_every_s=RECORD_FLUSH_S)
        self.step = 0

    def physics_step(self) -> None:
        env, s = self.env, self.env.sim
        self.step += 1
        t = self.step * env.physics_dt
        q = s.qpos[0].cpu().numpy().astype(np.float64)
        qd = s.qvel[0].cpu().numpy().astype(np.float64)
        sens = s.sensordata[0].cpu().numpy().astype(np.float64)
        qa, va = env.joint_qpos_idx.cpu().numpy(), env.joint_qvel_idx.cpu().numpy()
        tau = env.actuator.tau[0].cpu().numpy().astype(np.float64)
        self.writer.joint_states(t, q[qa], qd[va], tau)
        a = self.adr
        self.writer.imu(t, sens[a["imu_quat"] : a["imu_quat"] + 4], sens[a["imu_gyro"] : a["imu_gyro"] + 3],
                        sens[a["imu_acc"] : a["imu_acc"] + 3])
        b = env.base_qpos_adr
        self.writer.base_pose(t, q[b : b + 3], q[b + 3 : b + 7])

    def command(self) -> None:
        # The physics step that starts now is the first to apply the command; its states are
        # stamped at the step's end, (step + 1) * physics_dt.
        env = self.env
        t = self.step * env.physics_dt
        n = env.num_joints
        target = env.joint_pos_target[0].cpu().numpy().astype(np.float64)
        self.writer.joint_commands(t, target, np.zeros(n), np.zeros(n), env.kp.cpu().numpy().astype(np.float64),
                                   env.kd.cpu().numpy().astype(np.float64))

    def close(self) -> None:
        self.writer.close()

    def discard(self) -> None:
        """Close and delete the file: a failed rollout leaves nothing that would block a rerun."""
        try:
            self.writer.close()
        finally:
            Path(self.writer.path).unlink(missing_ok=True)


class _FiniteActions:
    """Counts the policy steps whose actions hold a NaN or inf, on the device.

    ``update`` adds to device tensors, with no host sync; ``check`` reads them (one sync) and
    raises a ConfigError naming the first such step.
    """

    def __init__(self, env, key: str):
        self.key = key
        self.bad_steps = torch.zeros((), dtype=torch.long, device=env.device)
        self.first_bad = torch.full((), -1, dtype=torch.long, device=env.device)
        self.step = torch.zeros((), dtype=torch.long, device=env.device)

    def update(self, actions: torch.Tensor) -> None:
        """actions: (num_envs, num_actions) of the current policy step."""
        bad = ~torch.isfinite(actions).all()
        self.first_bad = torch.where(bad & (self.first_bad < 0), self.step, self.first_bad)
        self.bad_steps += bad
        self.step += 1

    def check(self) -> None:
        if int(self.bad_steps):
            raise ConfigError(
                f"{self.key}: the policy returned non-finite actions (NaN or inf) in {int(self.bad_steps)} "
                f"of {int(self.step)} steps, first at step {int(self.first_bad)}; expected finite actions "
                "(do the checkpoint's weights or observation normalizer hold NaN?)")


#: Without a recording (which reads world 0 every physics step anyway), actions are checked every
#: this many policy steps and at the end, so the check costs no host sync per step.
FINITE_CHECK_EVERY = 50


class _Terminated(KeyboardInterrupt):
    """SIGTERM, raised as an interrupt so that the rollout's ``finally`` closes the recording."""


def _raise_terminated(signum, frame):
    raise _Terminated(f"signal {signum}")


VIDEO_SUFFIXES = (".mp4", ".mkv", ".avi", ".mov")
"""Containers that imageio's ffmpeg writer fills with its default H.264 (not .webm, which needs VP8/VP9)."""


class _Video:
    def __init__(self, env, path: str):
        import imageio.v2 as imageio
        import mujoco

        self.env, self.mujoco = env, mujoco
        w, h = env.cfg.scene.render_size
        self.renderer = mujoco.Renderer(env.mj_model, h, w)
        self.data = mujoco.MjData(env.mj_model)
        self.writer = imageio.get_writer(path, fps=round(1.0 / env.dt), macro_block_size=8)

    def frame(self) -> None:
        self.data.qpos[:] = self.env.sim.qpos[0].cpu().numpy()
        self.mujoco.mj_forward(self.env.mj_model, self.data)
        self.renderer.update_scene(self.data, camera="track")
        self.writer.append_data(self.renderer.render())

    def close(self) -> None:
        self.writer.close()
        self.renderer.close()


def play(cfg: RunCfg) -> dict:
    if cfg.record:
        # Physics-rate logging needs a Python hook inside the decimation loop, and IMU sensors.
        cfg.env.capture_graph = False
        cfg.env.scene.imu_sensors = True
    suffixes = {"video": VIDEO_SUFFIXES, "record": (".mcap",)}
    if cfg.record and cfg.record_encoding not in ("json", "ros2"):
        raise ConfigError(f"record_encoding: expected json or ros2, got {cfg.record_encoding!r}")
    for what, path in (("video", cfg.video), ("record", cfg.record)):
        if path and os.path.splitext(path)[1].lower() not in suffixes[what]:
            raise ConfigError(f"{what}: {path!r} needs one of the suffixes {', '.join(suffixes[what])}")
        if path and os.path.exists(path):
            raise ConfigError(f"{what}: {path!r} exists; choose a new file name (nothing is overwritten)")
        if path:
            check_creatable(path, what, error=ConfigError)
    env = make_env(cfg)
    policy = _policy(cfg, env)
    for path in (cfg.video, cfg.record):
        # Made once the env and the policy stand (a refused checkpoint leaves no empty folder behind), and
        # before the rollout, which would otherwise run to its end and fail at the first write.
        if path:
            os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    recorder = _Recorder(env, cfg.record, cfg.record_encoding) if cfg.record else None
    video = _Video(env, cfg.video) if cfg.video else None
    if recorder:
        step_physics = env.sim.physics_step

        def physics_and_record():
            step_physics()
            recorder.physics_step()

        env.sim.physics_step = physics_and_record
    obs = env.get_observations()
    total_reward = torch.zeros(env.num_envs, device=env.device)
    finite = _FiniteActions(env, "checkpoint" if cfg.checkpoint else "policy")
    falls = 0
    try:
        with torch.inference_mode():
            for step in range(cfg.steps):
                actions = policy(obs)
                finite.update(actions)
                if recorder:
                    finite.check()  # before the write: the recorder syncs every step anyway
                    # The command the drivers get this step is the one the env is about to apply.
                    env.joint_pos_target = env.default_joint_pos + env.action_scale * actions.clamp(
                        -env.cfg.actions.clip, env.cfg.actions.clip)
                    recorder.command()
                elif (step + 1) % FINITE_CHECK_EVERY == 0:
                    finite.check()
                obs, reward, done, _ = env.step(actions)
                total_reward += reward
                falls += int((done & env.terminations.terminated).sum().item())
                if video:
                    video.frame()
            finite.check()
    except KeyboardInterrupt:
        if recorder:
            recorder.close()
            print(f"interrupted: the recording {cfg.record} holds what was played until then",
                  file=sys.stderr)
        raise
    except Exception as e:
        if recorder:
            recorder.discard()
            note = f"; removed the partial recording {cfg.record}"
            if isinstance(e, ConfigError):
                raise ConfigError(f"{e}{note}") from None
            print(f"error during the rollout{note}", file=sys.stderr)
        raise
    finally:
        if recorder:
            recorder.close()
        if video:
            video.close()
    result = {"steps": cfg.steps, "mean_return": float(total_reward.mean()), "falls": falls,
              "final_joint_pos": env.joint_pos[0].tolist(), "final_joint_target": env.joint_pos_target[0].tolist()}
    print(f"played {cfg.steps} steps: mean return {result['mean_return']:.3f}, falls {falls}"
          + (f", video {cfg.video}" if cfg.video else "") + (f", recording {cfg.record}" if cfg.record else ""))
    return result


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    try:
        if (text := help_text(argv, __doc__, "legged_lab.play")) is not None:
            print(text)
            return 0
        cfg = load_run_cfg(argv)
        on_main_thread = threading.current_thread() is threading.main_thread()
        previous = signal.signal(signal.SIGTERM, _raise_terminated) if on_main_thread else None
        try:
            play(cfg)
        finally:
            if on_main_thread:
                signal.signal(signal.SIGTERM, previous)
    except _Terminated:
        return 128 + signal.SIGTERM
    except ConfigError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
