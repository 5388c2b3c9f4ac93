"""The least RMS jerk a hunter can fly with and still be captured by a given time.

Run: ``python bench/bench_jerk_floor.py`` (options: ``--distance`` (default 4.35 m, a Fig. 4
hunter's), ``--captures`` (capture times, s; default 3.5,3.73,4.0,4.2,4.4), ``--radius``
(0.3 m), ``--hold`` (1 s), ``--step`` (0.05 s)).

A straight rest-to-rest move of ``distance`` along one axis: the jerk is piecewise constant
on ``step``; the hunter must be within ``radius`` of the end for the ``hold`` before the
capture time, and at rest on the end at it. The quadratic programme (scipy's trust-constr)
minimises the integrated squared jerk; the RMS over the hunt window, start to capture, is
what the hunt report's ``rms_jerk_m_s3`` measures (there on a 0.2 s grid of the recorded
positions, which reads a little lower). Any time law, any strategy: no hunter can do
better. It also prints the minimum-jerk quintic that enters the capture radius a hold
before the capture time, the law the PSO strategy flies.
"""

from __future__ import annotations

import argparse
import math

import numpy as np
from scipy.optimize import LinearConstraint, minimize


def floor_rms(distance: float, capture: float, radius: float, hold: float,
              step: float) -> float:
    n = int(round(capture / step))
    a = np.array([[1.0, step, step * step / 2], [0.0, 1.0, step], [0.0, 0.0, 1.0]])
    b = np.array([step**3 / 6, step * step / 2, step])
    state = np.zeros((n + 1, 3, n))  # state k as a linear map of the jerks
    for k in range(n):
        state[k + 1] = a @ state[k]
        state[k + 1][:, k] += b
    inside = [k for k in range(n + 1) if k * step >= capture - hold - 1e-9]
    constraints = [
        LinearConstraint(state[inside, 0, :], distance - radius, distance + radius),
        LinearConstraint(state[-1], [distance, 0.0, 0.0], [distance, 0.0, 0.0]),
    ]
    res = minimize(lambda u: step * float(u @ u), np.zeros(n), jac=lambda u: 2 * step * u,
                   constraints=constraints, method="trust-constr",
                   options={"maxiter": 3000})
    return math.sqrt(float(np.mean(res.x**2)))


def quintic_rms(distance: float, capture: float, radius: float, hold: float) -> float:
    """The quintic whose arc reaches ``distance - radius`` at ``capture - hold``."""
    frac = 1.0 - radius / distance
    u = np.linspace(0.0, 1.0, 100001)
    q = u**3 * (10.0 - 15.0 * u + 6.0 * u * u)
    duration = (capture - hold) / float(u[np.searchsorted(q, frac)])
    squared = 720.0 * distance**2 / duration**5  # integrated over the flight
    return math.sqrt(squared / max(capture, duration))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--distance", type=float, default=4.35)
    p.add_argument("--captures", default="3.5,3.73,4.0,4.2,4.4")
    p.add_argument("--radius", type=float, default=0.3)
    p.add_argument("--hold", type=float, default=1.0)
    p.add_argument("--step", type=float, default=0.05)
    args = p.parse_args(argv)
    print(f"{args.distance} m, capture radius {args.radius} m, hold {args.hold} s")
    print(f"{'capture s':>9} {'floor rms jerk':>14} {'quintic':>8}")
    for capture in (float(c) for c in args.captures.split(",")):
        low = floor_rms(args.distance, capture, args.radius, args.hold, args.step)
        quintic = quintic_rms(args.distance, capture, args.radius, args.hold)
        print(f"{capture:>9.2f} {low:>14.2f} {quintic:>8.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
