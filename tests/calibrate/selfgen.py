"""Recordings made with the calibrator's own replay (the training actuator) and hidden effects:
for effects whose synth implementation differs from the training one (backlash), a test on a
matching model."""

from __future__ import annotations

import numpy as np


def record_with_replayer(tmp_path, effects: list[dict], duration_s: float = 8.0, seed: int = 0):
    """Replay the commands of the synth ``null`` case (fit and holdout) through ``Replayer`` with
    ``effects``, add the standard sensor noise, write both; returns (fit_path, holdout_path)."""
    from legged_lab.io import RecordingWriter, read_recording
    from tools.calibrate import effects as fx
    from tools.calibrate.replay import Replayer, Segment, prepare_trial
    from tools.calibrate.robot import load_robot
    from tools.calibrate.synth.cases import get_case
    from tools.calibrate.synth.generate import generate_case

    src = generate_case(get_case("null"), tmp_path / "src", duration_s=duration_s)
    robot = load_robot("go1")
    rng = np.random.default_rng(seed)
    out_paths = []
    for role in ("fit", "holdout"):
        rec = read_recording(src[role][0])
        tr = prepare_trial(rec)
        n = tr.n - 1
        rp = Replayer(robot, rec.setup, [tr], rec.base_pos, rec.base_quat, chunk=1, seg_len=n)
        mp = fx.apply_contract(fx.nominal_params(rp.mj_model, robot, rp.dadr), effects, robot.joint_names)
        o = rp.run([(mp, Segment(0, 0, n))])
        q, qd, tau = (o[k][0].numpy().astype(float) for k in ("q", "qd", "tau"))
        q += rng.normal(0, 1e-3, q.shape)
        qd += rng.normal(0, 0.03, qd.shape)
        tau += rng.normal(0, 0.15, tau.shape)
        t_state = tr.t0 + np.arange(n) * 0.002
        jc = rec.joint_commands
        path = tmp_path / f"{role}.mcap"
        with RecordingWriter(path, "go1", rec.setup, list(robot.joint_names), base_pos=tuple(rec.base_pos),
                             base_quat=tuple(rec.base_quat), description="selfgen") as w:
            k = 0
            for i in range(n):
                while k < len(jc.time) and jc.time[k] <= t_state[i] + 1e-9:
                    w.joint_commands(float(jc.time[k]), jc.position[k], jc.velocity[k], jc.effort[k], jc.kp[k], jc.kd[k])
                    k += 1
                w.joint_states(float(t_state[i]), q[i], qd[i], tau[i])
        out_paths.append(str(path))
    return out_paths[0], out_paths[1]
