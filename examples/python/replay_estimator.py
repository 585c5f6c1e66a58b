"""Replays the Kalman run dumped by `cargo run --release --example estimator -- --dump DIR`.

A second, independent implementation (numpy, explicit inverse of the innovation covariance) of
the Kalman filter with intermittent observations; it must reproduce the Rust estimates.

    python3 examples/python/replay_estimator.py DIR/replay.json

Exits non-zero if the largest relative deviation exceeds 1e-9.
"""

import json
import sys

import numpy as np


def replay(path):
    with open(path) as f:
        d = json.load(f)
    a, bu, c = np.array(d["ad"]), np.array(d["bud"]), np.array(d["c"])
    q, r = np.array(d["q"]), np.array(d["r"])
    x, p = np.array(d["x0"]), np.array(d["p0"])
    est = []
    for u, y, arrived in zip(d["inputs"], d["measurements"], d["arrived"]):
        x = a @ x + bu @ np.array(u)
        p = a @ p @ a.T + q
        if arrived:
            s = c @ p @ c.T + r
            k = p @ c.T @ np.linalg.inv(s)
            x = x + k @ (np.array(y) - c @ x)
            p = p - k @ c @ p
            p = 0.5 * (p + p.T)
        est.append(x)
    est = np.array(est)
    ref = np.array(d["kalman_estimates"])
    # Relative to each state's scale over the run (states are in m and m/s).
    scale = np.abs(ref).max(axis=0)
    dev = (np.abs(est - ref) / scale).max()
    pdev = np.abs(p - np.array(d["kalman_final_covariance"])).max() / np.abs(p).max()
    return dev, pdev, len(est), int(np.sum(d["arrived"]))


if __name__ == "__main__":
    dev, pdev, n, arrived = replay(sys.argv[1] if len(sys.argv) > 1 else "replay.json")
    print(f"{n} steps, {arrived} arrived; max relative deviation: estimates {dev:.3e}, final P {pdev:.3e}")
    sys.exit(0 if dev < 1e-9 and pdev < 1e-9 else 1)
