"""Benchmark one replan of the paper's method: assign + PSO + time-parameterise.

Run: ``python bench/bench_planning.py`` (options: ``--repeats``, ``--seed``).

Scenarios: 4 hunters from the paper's Fig. 5 starts, 8 and 20 hunters on a
ring of the same radius (5.66 m) at heights 3-5 m; target (0, 0, 8); with and
without the Fig. 6 cylinder (r 0.5 m, h 10 m at (2.5, 2.5)). Prints the
median and 90th-percentile wall time per replan over ``--repeats`` replans,
each with its own Generator drawn from one fixed seed, plus the total path
length, how many paths are feasible and the PSO iterations.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from gcs.hunt.allocation import assign_vertices  # noqa: E402
from gcs.hunt.formation import Formation  # noqa: E402
from gcs.hunt.obstacles import Cylinder  # noqa: E402
from gcs.hunt.pso import plan_paths  # noqa: E402
from gcs.hunt.trajectory import time_parameterise  # noqa: E402

TARGET = np.array([0.0, 0.0, 8.0])
FIG5_STARTS = np.array([(4, 4, 5), (4, -4, 3), (-4, 4, 3), (-4, -4, 4)], dtype=float)
FIG6_CYLINDER = Cylinder(center=(2.5, 2.5), radius=0.5, base=0.0, height=10.0)


def starts_for(n: int) -> np.ndarray:
    if n == 4:
        return FIG5_STARTS
    az = np.pi / 4 + 2 * np.pi * np.arange(n) / n
    z = 3.0 + 2.0 * (np.arange(n) % 3) / 2.0
    return np.column_stack([4 * np.sqrt(2) * np.cos(az), 4 * np.sqrt(2) * np.sin(az), z])


def replan(starts: np.ndarray, obstacles, rng: np.random.Generator):
    vertices = Formation("auto", 1.0).vertices(TARGET, starts.shape[0])
    assignment = assign_vertices(starts, vertices, TARGET, "cosine")
    result = plan_paths(starts, vertices[assignment], obstacles, rng)
    trajectories = [time_parameterise(p.points) for p in result.paths]
    return result, trajectories


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=30)
    parser.add_argument("--seed", type=int, default=2024)
    args = parser.parse_args(argv)
    master = np.random.default_rng(args.seed)
    print(f"{'hunters':>7} {'obstacle':>9} {'median ms':>10} {'p90 ms':>7} "
          f"{'total m':>8} {'feasible':>8} {'iters':>6}")
    for n in (4, 8, 20):
        starts = starts_for(n)
        for obstacles, label in (([], "none"), ([FIG6_CYLINDER], "cylinder")):
            replan(starts, obstacles, np.random.default_rng(0))  # warm caches
            times, lengths, iters, feasible = [], [], [], []
            for _ in range(args.repeats):
                rng = np.random.default_rng(master.integers(2**63))
                t0 = time.perf_counter()
                result, _ = replan(starts, obstacles, rng)
                times.append(time.perf_counter() - t0)
                lengths.append(result.total_length)
                iters.append(result.iterations)
                feasible.append(sum(p.feasible for p in result.paths))
            ms = 1e3 * np.array(times)
            print(f"{n:>7} {label:>9} {np.median(ms):>10.2f} {np.percentile(ms, 90):>7.2f} "
                  f"{np.median(lengths):>8.2f} {min(feasible):>4}/{n:<3} "
                  f"{int(np.median(iters)):>6}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
