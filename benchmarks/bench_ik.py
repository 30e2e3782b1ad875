"""IK benchmark: arpa's closed form and numerical solvers against peer libraries, in one process, on the
same targets. Prints a table; not a test.

Target sets (position only, the task every solver here can take):
  A  FK positions of random in-limit configurations (uniform in joint space, seeded);
  B  points on the table plane z = 0, uniform in area over the reachable ring 0.060-0.194 m, any azimuth.
Success = tip within 0.1 mm of the target (checked with arpa's FK) and every joint within its limits.
Times are per solve (wall clock, time.perf_counter around each call); batch rows give total / N.

Peers (optional, see benchmarks/requirements-peers.txt): ikpy, pybullet calculateInverseKinematics
(defaults, and 1000 iterations), roboticstoolbox-python ik_LM (C++; tolerance 1e-10 because its default
reports success on millimetre misses; joint limits on). A peer that is not installed is listed as such.

    .venv/bin/python benchmarks/bench_ik.py            # full run: 10,000 targets per set (~10 min)
    .venv/bin/python benchmarks/bench_ik.py --quick    # smoke run: 200 targets
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # single thread, so the batch figure is per core

import argparse  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import subprocess  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402

import numpy as np  # noqa: E402

from arpa import ik  # noqa: E402
from arpa.kinematics import tip_position  # noqa: E402
from arpa.model import load_arm  # noqa: E402
from arpa.urdf import urdf_path  # noqa: E402

SUCCESS_M = 1e-4


def target_set_a(arm, n, seed):
    rng = np.random.default_rng(seed)
    q = rng.uniform(arm.joint_limits[:, 0], arm.joint_limits[:, 1], (n, 5))
    return tip_position(arm, q), q


def target_set_b(n, seed, inner=0.060, outer=0.194):
    rng = np.random.default_rng(seed + 1)
    r = np.sqrt(rng.uniform(inner**2, outer**2, n))
    a = rng.uniform(-math.pi, math.pi, n)
    return np.column_stack([r * np.cos(a), r * np.sin(a), np.zeros(n)])


def score(arm, q, targets):
    """Success mask, errors (m) for answers q (N, 5) (NaN rows = no answer)."""
    q = np.asarray(q, dtype=float)
    have = ~np.isnan(q).any(axis=1)
    err = np.full(len(targets), np.inf)
    err[have] = np.linalg.norm(tip_position(arm, q[have]) - targets[have], axis=1)
    inside = np.zeros(len(targets), bool)
    inside[have] = arm.within_limits(q[have], tol=1e-9)
    return (err < SUCCESS_M) & inside, err


def run_scalar(fn, targets):
    qs, times = [], []
    for t in targets:
        t0 = time.perf_counter()
        q = fn(t)
        times.append(time.perf_counter() - t0)
        qs.append(q)
    return np.array(qs, dtype=float), np.array(times)


def arpa_solvers(arm):
    def closed(t):
        r = ik.solve(arm, t, method="closed_form")
        return r.q if r.ok else np.full(5, np.nan)

    def numerical(t):
        r = ik.solve(arm, t, method="numerical")
        return r.q if r.ok else np.full(5, np.nan)

    return {"arpa closed form (scalar)": closed, "arpa numerical (scalar)": numerical}


def peer_solvers(arm, name):
    """Each peer as fn(target) -> q (5,), or a string saying why it is missing."""
    path = str(urdf_path(name))
    out = {}
    try:
        import ikpy.chain

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            chain = ikpy.chain.Chain.from_urdf_file(path, base_elements=["base_link"],
                                                    active_links_mask=[False] + [True] * 5 + [False])
        out["ikpy 4 (defaults)"] = lambda t: chain.inverse_kinematics(t)[1:6]
    except ImportError:
        out["ikpy"] = "not installed"
    try:
        import pybullet as p

        cid = p.connect(p.DIRECT)
        body = p.loadURDF(path, useFixedBase=True, physicsClientId=cid)

        def bullet(iterations):
            def fn(t):
                for j in range(5):
                    p.resetJointState(body, j, 0.0, physicsClientId=cid)
                kw = {} if iterations is None else dict(maxNumIterations=iterations, residualThreshold=1e-10)
                return np.array(p.calculateInverseKinematics(body, 5, list(t), physicsClientId=cid, **kw))
            return fn

        out["pybullet (defaults)"] = bullet(None)
        out["pybullet (1000 iterations)"] = bullet(1000)
    except ImportError:
        out["pybullet"] = "not installed"
    try:
        import roboticstoolbox as rtb

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            robot = rtb.Robot.URDF(path)
        mask = np.array([1.0, 1, 1, 0, 0, 0])

        def lm(t):
            T = np.eye(4)
            T[:3, 3] = t
            return np.asarray(robot.ik_LM(T, mask=mask, tol=1e-10, joint_limits=True).q, dtype=float)

        out["roboticstoolbox ik_LM (C++)"] = lm
    except ImportError:
        out["roboticstoolbox"] = "not installed"
    return out


def machine():
    cpu = platform.processor() or "?"
    try:
        for line in subprocess.run(["lscpu"], capture_output=True, text=True).stdout.splitlines():
            if line.startswith("Model name"):
                cpu = line.split(":", 1)[1].strip()
    except OSError:
        pass
    return f"{time.strftime('%Y-%m-%d %H:%M %Z')}, {os.cpu_count()} CPUs, {cpu}, Python {platform.python_version()}, numpy {np.__version__}"


def row(label, set_name, ok, err, times=None, batch_s=None):
    n = len(ok)
    max_err = f"{np.max(err[ok]) * 1000:.1e}" if ok.any() else "-"
    med_err = np.median(err) * 1000
    med_err = f"{med_err:.1e}" if np.isfinite(med_err) else "none"
    if batch_s is not None:
        med = f"{batch_s / n * 1e6:.2f}"
        p95 = f"{n / batch_s:,.0f}/s"
    else:
        med, p95 = f"{np.median(times) * 1e6:.0f}", f"{np.percentile(times, 95) * 1e6:.0f}"
    print(f"| {label:<35} | {set_name}   | {n:>6} | {ok.mean() * 100:6.1f} % | {med:>9} | {p95:>11} | {max_err:>23} | {med_err:>13} |")


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--arm", default="arpa2018")
    parser.add_argument("--n", type=int, default=10_000, help="targets per set for arpa and fast peers")
    parser.add_argument("--n-slow", type=int, default=1000, help="targets per set for ikpy (about 10 ms each)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--quick", action="store_true", help="200 targets per set")
    args = parser.parse_args()
    n = 200 if args.quick else args.n
    n_slow = min(n, args.n_slow)
    arm = load_arm(args.arm)
    sets = {"A": target_set_a(arm, n, args.seed)[0], "B": target_set_b(n, args.seed)}
    q_true = target_set_a(arm, n, args.seed)[1]
    print(f"arm {arm.name}; {machine()}")
    print("success = error < 0.1 mm and within limits; time per solve in us (batch rows: total/N and targets/s);\n"
          "median error over all targets (arpa returns no answer when it reports failure: inf)\n")
    print(f"| {'solver':<35} | set | {'N':>6} | success  | median us | p95 us/rate | max err of successes mm | median err mm |")
    print(f"|{'-' * 37}|-----|{'-' * 8}|----------|{'-' * 11}|{'-' * 13}|{'-' * 25}|{'-' * 15}|")
    for set_name, targets in sets.items():
        for label, fn in arpa_solvers(arm).items():
            qs, times = run_scalar(fn, targets)
            ok, err = score(arm, qs, targets)
            row(label, set_name, ok, err, times)
        if set_name == "A":  # the pointer task proper: pitch known (from the configuration that made the target)
            pitch = ik.pointer_pitch(arm, q_true)
            qs, times = run_scalar(lambda k: ik.solve(arm, targets[int(k)], pitch=pitch[int(k)]).q, np.arange(n))
            ok, err = score(arm, qs, targets)
            row("arpa closed form, pitch given", set_name, ok, err, times)
            t0 = time.perf_counter()
            q, _ = ik.solve_many(arm, targets, pitch=pitch)
            row("arpa closed form batch, pitch given", set_name, *score(arm, q, targets),
                batch_s=time.perf_counter() - t0)
        t0 = time.perf_counter()
        q, _ = ik.solve_many(arm, targets)
        row("arpa closed form batch", set_name, *score(arm, q, targets), batch_s=time.perf_counter() - t0)
        t0 = time.perf_counter()
        q, _ = ik.solve_many(arm, targets, method="numerical")
        row("arpa numerical batch", set_name, *score(arm, q, targets), batch_s=time.perf_counter() - t0)
        for label, fn in peer_solvers(arm, args.arm).items():
            if isinstance(fn, str):
                print(f"| {label:<35} | {set_name}   | {fn} |")
                continue
            sub = targets[:n_slow] if label.startswith("ikpy") else targets
            qs, times = run_scalar(fn, sub)
            ok, err = score(arm, qs, sub)
            row(label, set_name, ok, err, times)


if __name__ == "__main__":
    main()
