"""Time the full read of a 60 s recording in both encodings, and fingerprint what it returns.

    python experiments/recording_read/bench.py label=NAME [reads=7] [duration_s=60] [baseline=COMMIT]

The recording is a floating-base Go1 (12 joints) at the rates of the synthetic generator's
defaults (``tools/calibrate/synth``): /joint_states, /joint_commands and /imu at 500 Hz,
/base_pose at 100 Hz; values are seeded random float64, so the file is the same on every run.
It is written once per encoding (JSON and ROS 2/CDR) with ``write_recording`` into a temporary
folder, read once to warm up, then read ``reads`` times with ``read_recording``; the medians of
wall-clock and of process CPU time are the figures (on a CPU shared with other work the CPU time
is the steadier one).

Every run stores under ``results.json[label]`` its timings, the SHA-256 of each written file and
of every array the read returns, and its provenance (commit, CPU, command, date, versions).
If ``results.json`` holds other labels, the run says whether its arrays and files are
bit-identical to theirs (exit status 1 if not) and the ratio of its median read times to theirs.

``baseline=COMMIT`` also reads the same files, alternating read by read, with the single-file
``legged_lab/io/recording.py`` of that commit (loaded from ``git show``), so that the two
versions are timed under the same machine load; that comparison goes under
``results.json[label]["interleaved"]``.
"""

from __future__ import annotations

import datetime
import hashlib
import importlib.util
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
RESULTS = HERE / "results.json"

GO1_JOINTS = [f"{leg}_{part}_joint" for leg in ("FR", "FL", "RR", "RL") for part in ("hip", "thigh", "calf")]
RATES_HZ = {"/joint_states": 500.0, "/joint_commands": 500.0, "/imu": 500.0, "/base_pose": 100.0}
ENCODINGS = ("json", "ros2")
SEED = 0
WHAT = (
    "Seconds for read_recording of a 60 s floating-base Go1 recording (12 joints; joint states, "
    "commands and IMU at 500 Hz, base pose at 100 Hz), median of `reads` reads after one warm-up, "
    "per encoding, as wall-clock seconds (read_s) and process CPU seconds (read_cpu_s, the figure "
    "that a CPU shared with other work disturbs least); SHA-256 of the written files and of every "
    "returned array."
)


def parse_args(argv: list[str]) -> dict[str, str]:
    args = {"reads": "7", "duration_s": "60", "baseline": ""}
    for item in argv:
        key, sep, value = item.partition("=")
        if not sep or key not in (*args, "label"):
            raise SystemExit(
                f"expected key=value with key in label, reads, duration_s, baseline; got {item!r}"
            )
        args[key] = value
    if not args.get("label"):
        raise SystemExit("label=NAME is required (e.g. label=after_split)")
    return args


def make_recording(io, duration_s: float):
    """A seeded floating-base recording at RATES_HZ; times start at 3.0 s, commands 0.1 ms later."""
    rng = np.random.default_rng(SEED)
    J = len(GO1_JOINTS)

    def times(topic: str, offset_s: float) -> np.ndarray:
        n = int(round(duration_s * RATES_HZ[topic]))
        return 3.0 + offset_s + np.arange(n) / RATES_HZ[topic]

    def quats(n: int) -> np.ndarray:
        q = rng.standard_normal((n, 4))
        return q / np.linalg.norm(q, axis=1, keepdims=True)

    ts, tc = times("/joint_states", 0.0), times("/joint_commands", 1e-4)
    ti, tb = times("/imu", 0.0), times("/base_pose", 0.0)
    return io.Recording(
        robot="go1",
        setup="floating_base",
        control="joint_pd",
        joint_names=list(GO1_JOINTS),
        joint_states=io.JointStates(
            ts,
            rng.normal(0, 1.0, (len(ts), J)),
            rng.normal(0, 10, (len(ts), J)),
            rng.normal(0, 5, (len(ts), J)),
        ),
        joint_commands=io.JointCommands(
            tc,
            rng.normal(0, 1.0, (len(tc), J)),
            rng.normal(0, 10, (len(tc), J)),
            rng.normal(0, 5, (len(tc), J)),
            np.full((len(tc), J), 30.0),
            np.full((len(tc), J), 0.8),
        ),
        imu=io.ImuSamples(
            ti, quats(len(ti)), rng.normal(0, 2, (len(ti), 3)), rng.normal(0, 9.8, (len(ti), 3))
        ),
        base_pose=io.BasePoses(tb, rng.normal(0, 1, (len(tb), 3)), quats(len(tb))),
        description="experiments/recording_read benchmark",
    )


def array_hashes(rec) -> dict[str, str]:
    """SHA-256 of dtype, shape and bytes of every array a read returned, by topic.field."""
    out = {}
    for topic, fields in (
        ("joint_states", ("time", "position", "velocity", "effort")),
        ("joint_commands", ("time", "position", "velocity", "effort", "kp", "kd")),
        ("imu", ("time", "orientation", "angular_velocity", "linear_acceleration")),
        ("base_pose", ("time", "position", "orientation")),
    ):
        for f in fields:
            a = np.ascontiguousarray(getattr(getattr(rec, topic), f))
            h = hashlib.sha256(f"{a.dtype.str}{a.shape}".encode())
            h.update(a.tobytes())
            out[f"{topic}.{f}"] = h.hexdigest()
    return out


def file_sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def load_baseline(commit: str):
    """The single-file recording module of ``commit``, imported under a private name."""
    text = subprocess.run(
        ["git", "show", f"{commit}:legged_lab/io/recording.py"],
        cwd=REPO,
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    tmp = Path(tempfile.mkdtemp()) / "recording_baseline.py"
    tmp.write_text(text)
    spec = importlib.util.spec_from_file_location("recording_baseline", tmp)
    module = importlib.util.module_from_spec(spec)
    sys.modules["recording_baseline"] = module  # dataclasses look their module up here
    spec.loader.exec_module(module)
    return module


def timed_read(read, path: Path, cpu_s: list[float] | None = None):
    """(wall seconds, Recording); appends the process CPU seconds of the read to cpu_s."""
    c0, t0 = time.process_time(), time.perf_counter()
    rec = read(path)
    wall = time.perf_counter() - t0
    if cpu_s is not None:
        cpu_s.append(time.process_time() - c0)
    return wall, rec


def summary(seconds: list[float]) -> dict:
    return {"median": statistics.median(seconds), "min": min(seconds), "all": seconds}


def provenance(argv: list[str]) -> dict:
    def git(*cmd: str) -> str:
        return subprocess.run(["git", *cmd], cwd=REPO, capture_output=True, text=True).stdout.strip()

    cpu = next(
        (line.split(":", 1)[1].strip() for line in open("/proc/cpuinfo") if line.startswith("model name")),
        platform.processor(),
    )
    import mcap

    return {
        "commit": git("rev-parse", "HEAD"),
        "uncommitted_changes_in_legged_lab_io": bool(git("status", "--porcelain", "legged_lab/io")),
        "device": f"{cpu}, {os.cpu_count()} logical cores",
        "load_average_1min_at_start": round(os.getloadavg()[0], 2),
        "command": " ".join(["python", "experiments/recording_read/bench.py", *argv]),
        "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "mcap": getattr(mcap, "__version__", "unknown"),
    }


def compare(label: str, run: dict, results: dict) -> bool:
    """Print identity and speed against the other labels in results; True if all identical."""
    identical = True
    for other, prev in results.items():
        if other == label or not isinstance(prev, dict) or "array_sha256" not in prev:
            continue
        same_arrays = prev["array_sha256"] == run["array_sha256"]
        same_files = prev["file_sha256"] == run["file_sha256"]
        identical &= same_arrays and same_files
        ratios = {e: run["read_cpu_s"][e]["median"] / prev["read_cpu_s"][e]["median"] for e in ENCODINGS}
        print(
            f"vs {other}: arrays identical {same_arrays}, files identical {same_files}, "
            + ", ".join(f"{e} read CPU time ratio {r:.3f}" for e, r in ratios.items())
        )
    return identical


def main(argv: list[str]) -> int:
    args = parse_args(argv)
    sys.path.insert(0, str(REPO))
    from legged_lab.io import recording as io

    reads, duration_s = int(args["reads"]), float(args["duration_s"])
    baseline = load_baseline(args["baseline"]) if args["baseline"] else None
    run: dict = {"provenance": provenance(argv), "reads": reads}
    rec = make_recording(io, duration_s)
    run["recording"] = {
        "duration_s": duration_s,
        "joints": len(GO1_JOINTS),
        "rates_hz": RATES_HZ,
        "messages": {t: int(round(duration_s * r)) for t, r in RATES_HZ.items()},
    }
    run.update(write_s={}, file_bytes={}, file_sha256={}, read_s={}, read_cpu_s={}, array_sha256={})
    interleaved: dict = {}
    with tempfile.TemporaryDirectory() as tmp:
        for enc in ENCODINGS:
            path = Path(tmp) / f"bench_{enc}.mcap"
            t0 = time.perf_counter()
            io.write_recording(path, rec, encoding=enc)
            run["write_s"][enc] = time.perf_counter() - t0
            run["file_bytes"][enc] = path.stat().st_size
            run["file_sha256"][enc] = file_sha256(path)
            _, got = timed_read(io.read_recording, path)  # warm-up
            hashes = array_hashes(got)
            new_s, old_s, new_cpu, old_cpu = [], [], [], []
            for _ in range(reads):
                s, got = timed_read(io.read_recording, path, new_cpu)
                new_s.append(s)
                assert array_hashes(got) == hashes, "two reads of one file differ"
                if baseline is not None:
                    s, old = timed_read(baseline.read_recording, path, old_cpu)
                    old_s.append(s)
            run["read_s"][enc] = summary(new_s)
            run["read_cpu_s"][enc] = summary(new_cpu)
            run["array_sha256"][enc] = hashes
            if baseline is not None:
                interleaved[enc] = {
                    "baseline_read_s": summary(old_s),
                    "read_s": summary(new_s),
                    "baseline_read_cpu_s": summary(old_cpu),
                    "read_cpu_s": summary(new_cpu),
                    "ratio_of_medians": statistics.median(new_s) / statistics.median(old_s),
                    "cpu_ratio_of_medians": statistics.median(new_cpu) / statistics.median(old_cpu),
                    "arrays_identical_to_baseline": array_hashes(old) == hashes,
                }
            print(
                f"{enc}: {run['file_bytes'][enc] / 1e6:.1f} MB, write {run['write_s'][enc]:.2f} s, "
                f"read median {run['read_s'][enc]['median']:.3f} s (min {run['read_s'][enc]['min']:.3f} s), "
                f"CPU median {run['read_cpu_s'][enc]['median']:.3f} s"
            )
    if baseline is not None:
        run["interleaved"] = {"baseline_commit": args["baseline"], **interleaved}
        for enc, v in interleaved.items():
            print(
                f"{enc}: interleaved with {args['baseline'][:10]}: ratio {v['ratio_of_medians']:.3f} "
                f"(CPU {v['cpu_ratio_of_medians']:.3f}), "
                f"arrays identical {v['arrays_identical_to_baseline']}"
            )

    results = json.loads(RESULTS.read_text()) if RESULTS.exists() else {}
    identical = compare(args["label"], run, results)
    if baseline is not None:
        identical &= all(v["arrays_identical_to_baseline"] for v in interleaved.values())
    results[args["label"]] = run
    results["what"] = WHAT
    before, after = results.get("before_split"), results.get("after_split")
    if before and after:
        results["after_split_vs_before_split"] = {
            "read_time_ratio_of_medians": {
                e: after["read_s"][e]["median"] / before["read_s"][e]["median"] for e in ENCODINGS
            },
            "read_cpu_time_ratio_of_medians": {
                e: after["read_cpu_s"][e]["median"] / before["read_cpu_s"][e]["median"] for e in ENCODINGS
            },
            "arrays_identical": after["array_sha256"] == before["array_sha256"],
            "files_identical": after["file_sha256"] == before["file_sha256"],
        }
    RESULTS.write_text(json.dumps(results, indent=2) + "\n")
    return 0 if identical else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
