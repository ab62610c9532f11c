"""IAE against the operator's target, from an MCAP log's samples (an independent check
of ``tankctl analyze``, which until issue 12's analyze fix reports the error against
the setpoint path the law sees). Also the figures of docs/control.md's table from the
raw samples: overshoot and settling per step (level smoothed over 1 s), TV of u.

    python scripts/iae_from_log.py runs/RUN.mcap [--load-at 1000]
"""

from __future__ import annotations

import argparse

import numpy as np

from tankctl.log.read import read_run


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("log")
    p.add_argument("--load-at", type=float, help="a load step starts here (s): its recovery")
    args = p.parse_args()
    data = read_run(args.log)
    s = data.samples
    t, level, u = s["t_s"], s["level_pct"], s["u_v"]
    profile = (data.config or {}).get("profile") or {}
    points = sorted((float(x["t_s"]), float(x["pct"])) for x in profile["setpoints"])
    target = np.zeros_like(t)
    for t0, pct in points:
        target[t >= t0 - 1e-9] = pct
    dt = np.diff(t, append=t[-1] + np.median(np.diff(t)))
    e_v = (target - level) * 0.05
    print(f"IAE vs target {np.sum(np.abs(e_v) * dt):.2f} V·s over {t[-1] - t[0]:.0f} s")
    print(f"TV of u {np.sum(np.abs(np.diff(u))) / (t[-1] - t[0]):.4f} V/s")
    half = 5  # 1 s centred window at 100 ms
    kernel = np.ones(2 * half + 1) / (2 * half + 1)
    ends = [pt[0] for pt in points[1:]] + [t[-1] + 1.0]
    dists = [float(d["t_s"]) for d in profile.get("disturbances") or ()]
    for (t0, pct), t1 in zip(points, ends, strict=True):
        t1 = min([t1, *[d for d in dists if d > t0]])
        w = (t >= t0 - 1e-9) & (t < t1 - 1e-9)
        y = np.convolve(level[w], kernel, mode="same")
        edge = np.convolve(np.ones(w.sum()), kernel, mode="same")
        y = y / edge
        start = float(np.mean(level[(t <= t0 + 1e-9) & (t >= t0 - 0.5)]))
        size = pct - start
        over = max(0.0, float(np.max((y - pct) * np.sign(size))) / abs(size) * 100.0)
        outside = np.flatnonzero(np.abs(y - pct) > 0.02 * abs(size))
        settle = (outside[-1] + 1) * 0.1 if outside.size else 0.0
        print(f"step {start:.1f} -> {pct:g} %: overshoot {over:.2f} %, settling {settle:.1f} s")
    if args.load_at is not None:
        w = t >= args.load_at - 1e-9
        y = np.convolve(level[w], kernel, mode="same") / np.convolve(
            np.ones(w.sum()), kernel, mode="same"
        )
        out = np.flatnonzero(np.abs(y - target[w]) > 0.2)
        rec = (out[-1] + 1) * 0.1 if out.size else 0.0
        print(f"load at {args.load_at:g} s: back within ±0.2 % after {rec:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
