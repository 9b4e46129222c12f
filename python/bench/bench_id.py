"""Batch inverse dynamics of 1e6 states from Python: gearbot's batch call
(one thread, and split over two threads), against Pinocchio's Python
`rnea` called in a loop and against the same batch loop in Rust
(python/bench/rust_batch.rs), on one robot: the 6-joint `ur_like` URDF
fixture, imported by both (no drives: rigid-body dynamics, which is what
Pinocchio's rnea computes; gearbot adds the URDF's damping and friction).

    py=$(bash scripts/pyenv.sh)
    "$py" python/bench/bench_id.py [STATES]

Prints the Markdown section of BENCHMARKS.md (wall times: medians of
repeated runs, the slow Pinocchio loop's best of 3).
"""

import os
import platform
import subprocess
import sys
import threading
import time

import numpy as np
import pinocchio as pin

import gearbot

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
URDF = os.path.join(ROOT, "gearbot-robot", "tests", "urdf", "ur_like.urdf")
OUT = os.path.join(ROOT, "target", "python-bench")
COUNT = int(float(sys.argv[1])) if len(sys.argv) > 1 else 1_000_000


def median_time(f, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def main():
    os.makedirs(OUT, exist_ok=True)
    robot = gearbot.Robot.from_urdf(URDF)
    n = robot.n_joints
    rng = np.random.default_rng(1)
    q, qd, qdd = (rng.uniform(-1, 1, (COUNT, n)) for _ in range(3))
    load_start = os.getloadavg()

    batch = median_time(lambda: robot.inverse_dynamics(q, qd, qdd), 5)

    def two_threads():
        half = COUNT // 2
        parts = [slice(0, half), slice(half, COUNT)]
        ts = [threading.Thread(target=robot.inverse_dynamics, args=(q[p], qd[p], qdd[p])) for p in parts]
        for t in ts:
            t.start()
        for t in ts:
            t.join()

    threaded = median_time(two_threads, 5)

    loop_count = min(COUNT, 100_000)

    def single_calls():
        for k in range(loop_count):
            robot.inverse_dynamics(q[k], qd[k], qdd[k])

    single = median_time(single_calls, 3) * COUNT / loop_count

    model = pin.buildModelFromUrdf(URDF)
    data = model.createData()
    assert model.nq == n and model.nv == n, "ur_like has only 1-dof revolute joints"

    def pinocchio_loop():
        for k in range(COUNT):
            pin.rnea(model, data, q[k], qd[k], qdd[k])

    pinocchio = min(median_time(pinocchio_loop, 1) for _ in range(3))

    robot_file = os.path.join(OUT, "ur_like.toml")
    with open(robot_file, "w") as f:
        f.write(robot.to_toml())
    manifest = os.path.join(ROOT, "python", "Cargo.toml")
    subprocess.run(["cargo", "build", "--release", "-q", "--manifest-path", manifest, "--example", "rust_batch"], check=True)
    # python/test.sh builds into the workspace's target folder (CARGO_TARGET_DIR).
    target = os.environ.get("CARGO_TARGET_DIR", os.path.join(ROOT, "python", "target"))
    exe = os.path.join(target, "release", "examples", "rust_batch")
    line = subprocess.run([exe, robot_file, str(COUNT), "5"], check=True, capture_output=True, text=True).stdout
    fields = dict(kv.split("=") for kv in line.split()[1:])
    rust = float(fields["median_ns_per_state"]) * COUNT * 1e-9
    load_end = os.getloadavg()

    per = lambda s: s / COUNT * 1e9  # noqa: E731
    rows = [
        ("gearbot `Robot.inverse_dynamics`, one batch call", batch),
        ("gearbot, the batch split over 2 Python threads", threaded),
        ("gearbot, one call per state in a Python loop", single),
        ("Pinocchio `pin.rnea`, one call per state in a Python loop", pinocchio),
        ("Rust: the same batch loop without Python (`rust_batch`)", rust),
    ]
    print(f"## Python: batch inverse dynamics of {COUNT:.0e} states (`python/bench/bench_id.py`)\n")
    print(
        "The 6-joint `ur_like` URDF fixture imported by both (`Robot.from_urdf`, "
        "`pin.buildModelFromUrdf`), float64 states uniform in [-1, 1); gearbot adds the "
        "URDF's damping and Coulomb friction to the rigid-body torques Pinocchio computes. "
        "The batch rows: medians of 5 runs; gearbot's one-call-per-state loop: median of 3 "
        f"runs on {loop_count} states, scaled; Pinocchio's loop: best of 3 runs. "
        "Regenerate with `\"$(bash scripts/pyenv.sh)\" python/bench/bench_id.py`.\n"
    )
    print(f"- {platform.processor() or platform.machine()}, {os.cpu_count()} cores; Python {platform.python_version()}, "
          f"numpy {np.__version__}, Pinocchio {pin.__version__}")
    print(f"- load average (1, 5, 15 min): {' '.join(f'{x:.2f}' for x in load_start)} at the start, "
          f"{' '.join(f'{x:.2f}' for x in load_end)} at the end\n")
    print("| route | total, s | ns per state | ÷ gearbot batch |")
    print("|---|---:|---:|---:|")
    for name, s in rows:
        print(f"| {name} | {s:.3f} | {per(s):.0f} | {s / batch:.2f} |")


if __name__ == "__main__":
    main()
