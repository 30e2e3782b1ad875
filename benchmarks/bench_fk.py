"""Forward-kinematics throughput: one configuration at a time and a batch of 100,000 (prints figures).

Run: .venv/bin/python benchmarks/bench_fk.py
"""

import platform
import time

import numpy as np

from arpa.kinematics import tip_position
from arpa.model import load_arm


def best_of(fn, repeats=5):
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def main():
    arm = load_arm("arpa2018")
    rng = np.random.default_rng(0)
    batch = rng.uniform(*arm.joint_limits.T, size=(100_000, 5))
    singles = batch[:2000]

    t_single = best_of(lambda: [tip_position(arm, q) for q in singles]) / len(singles)
    t_batch = best_of(lambda: tip_position(arm, batch))
    print(f"machine: {platform.processor() or platform.machine()}, numpy {np.__version__}")
    print(f"FK, one configuration per call: {t_single * 1e6:.1f} us per call ({1 / t_single:,.0f} per s)")
    print(f"FK, batch of 100,000: {t_batch * 1e3:.1f} ms ({len(batch) / t_batch:,.0f} configurations per s)")


if __name__ == "__main__":
    main()
