"""The Python package against scikit-learn, in one run (issue #15's targets). Prints each figure
beside scikit-learn's and the ratio.

    python crates/dexmanip-py/bench/bench_vs_sklearn.py          # after pip install (release)

Forest: 29,000 x 15 -> 3 (the forest crate's synthetic set), 200 trees, depth 30, n_jobs=2: fit
time, single-row predict latency (median of 2,000 calls), batch predict (10,000 rows, one job),
R2 on 10,000 held-out rows, and the binding's overhead per single-row call (the median call from
Python minus the median native call on the same row, timed in Rust: medians, because on a loaded
machine a mean counts the time the process waits for a core). Collect: 29,000 pairs over 500 triangles.
Alg. 1: the same goals driven with the native simulated hand and with a Python one over the same
simulation; the overhead per iteration is the difference.
Environment: BENCH_TREES (default 200) for a quicker look.
"""

import os
import statistics
import time

import numpy as np
from sklearn.ensemble import RandomForestRegressor as SkForest
from sklearn.metrics import r2_score

from dexmanip import _native, control, energy
from dexmanip.forest import RandomForestRegressor


def timed(f, *a, **k):
    t = time.perf_counter()
    out = f(*a, **k)
    return time.perf_counter() - t, out


def latency(f, row, n=2000):
    for _ in range(50):
        f(row)
    ts = []
    for _ in range(n):
        t = time.perf_counter()
        f(row)
        ts.append(time.perf_counter() - t)
    return statistics.median(ts)


def main():
    trees = int(os.environ.get("BENCH_TREES", "200"))
    X, y = _native.synthetic_15x3(29_000, 1)
    Xt, yt = _native.synthetic_15x3(10_000, 2)
    print(f"forest: 29,000 x 15 -> 3, {trees} trees, depth 30, n_jobs=2")
    ours = RandomForestRegressor(trees, max_depth=30, random_state=0, n_jobs=2)
    theirs = SkForest(trees, max_depth=30, random_state=0, n_jobs=2)
    t_ours, _ = timed(ours.fit, X, y)
    t_sk, _ = timed(theirs.fit, X, y)
    print(f"  fit: ours {t_ours:.2f} s, scikit-learn {t_sk:.2f} s, {t_sk / t_ours:.1f}x (target >= 6x)")
    row = np.ascontiguousarray(Xt[:1])  # the same row as the native timing below
    theirs.set_params(n_jobs=1)
    l_ours = latency(ours.predict, row)
    l_sk = latency(theirs.predict, row, n=300)
    print(f"  predict one row: ours {l_ours * 1e6:.1f} us, scikit-learn {l_sk * 1e6:.0f} us, "
          f"{l_sk / l_ours:.0f}x (target >= 300x)")
    ours.set_params(n_jobs=1)
    b_ours, p_ours = timed(ours.predict, Xt)
    b_sk, p_sk = timed(theirs.predict, Xt)
    print(f"  predict 10,000 rows: ours {b_ours * 1e3:.1f} ms, scikit-learn {b_sk * 1e3:.1f} ms, "
          f"{b_sk / b_ours:.1f}x (target >= 4x)")
    r_ours, r_sk = r2_score(yt, p_ours), r2_score(yt, p_sk)
    print(f"  R2: ours {r_ours:.4f}, scikit-learn {r_sk:.4f}, difference {abs(r_ours - r_sk):.4f} (target <= 0.002)")
    # The native cost of the same call, timed in a Rust loop on the same row.
    native = ours._forest
    per_row = native._native_predict_seconds(np.ascontiguousarray(Xt[0]), 2000)
    out = np.empty(3)
    raw = latency(lambda r: native.predict_into(r, out), np.ascontiguousarray(Xt[0]))
    print(f"  binding overhead per single-row call: predict {(l_ours - per_row) * 1e6:.2f} us, "
          f"predict_into {(raw - per_row) * 1e6:.2f} us (native per row {per_row * 1e6:.2f} us; target <= 3 us)")

    t_collect, (f, *_rest) = timed(energy.collect, 29_000, 500, 0)
    print(f"collect(29000, 500): {t_collect:.2f} s for {f.shape[0]} pairs (target <= 1.5 s)")

    sides = [0.073, 0.052, 0.073]
    sims = [control.Simulation(sides) for _ in range(2)]
    goals = np.array(sims[0].start_pom) + np.random.default_rng(0).uniform(-0.006, 0.006, (40, 3))
    native_c = control.PomController(sims[0], sims[0], "model", max_iterations=100)
    py_c = control.PomController(
        control.SimulatedHand(sims[1]), control.SimulatedTracker(sims[1]), sims[1].exact_map(),
        max_iterations=100,
    )
    t_n, o_n = timed(native_c.run_waypoints, goals)
    t_p, o_p = timed(py_c.run_waypoints, goals)
    it_n = sum(o["iterations"] for o in o_n)
    it_p = sum(o["iterations"] for o in o_p)
    same = it_n == it_p and all(abs(a["error"] - b["error"]) < 1e-12 for a, b in zip(o_n, o_p))
    print(f"Alg. 1, {len(goals)} goals: native hand {t_n / it_n * 1e6:.1f} us/iteration, Python hand "
          f"{t_p / it_p * 1e6:.1f} us/iteration, binding overhead {(t_p / it_p - t_n / it_n) * 1e6:.1f} us "
          f"(target <= 50 us); same run: {same} ({it_n} iterations)")


if __name__ == "__main__":
    main()
