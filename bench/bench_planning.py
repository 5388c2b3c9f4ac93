"""Benchmark one replan of the paper's method: assign + PSO + time-parameterise.

Run: ``python bench/bench_planning.py`` (options: ``--repeats``, ``--seed``, ``--sizes``;
pin it to one core with ``taskset -c 0`` to measure "on one core").

Scenarios: 4 hunters from the paper's Fig. 5 starts, 8 and 20 hunters on a ring of the
same radius (5.66 m) at heights 3-5 m; target (0, 0, 8); with and without the Fig. 6
cylinder (r 0.5 m, h 10 m at (2.5, 2.5)). Then the swarm arena (``clutter``): the shipped
swarm scenarios' five pillars (r 0.4 m, h 14 m, ring of 6.5 m) and sphere (r 0.6 m at
(-4.5, -6, 9.5)), target (0, 0, 7.5), hunters on a ring of 10 m (64: 12 m) at heights
2 / 3.5 / 5 m, formations the tilted solids of swarm8 / swarm20 (the paper's tetrahedron
for 4, a 64-point spread of size 3 m for 64), with and without the obstacles. Prints the
median and 90th-percentile wall time per replan over ``--repeats`` replans, each with its
own Generator drawn from one fixed seed, plus the total path length, how many paths are
feasible and the PSO iterations; ``cpu ms`` is the median process CPU time per replan
(what a replan costs on a shared machine, where wall time also counts the neighbours).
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
from gcs.hunt.obstacles import Cylinder, Sphere  # noqa: E402
from gcs.hunt.pso import plan_paths  # noqa: E402
from gcs.hunt.trajectory import time_parameterise  # noqa: E402

TARGET = np.array([0.0, 0.0, 8.0])
FIG5_STARTS = np.array([(4, 4, 5), (4, -4, 3), (-4, 4, 3), (-4, -4, 4)], dtype=float)
FIG6_CYLINDER = Cylinder(center=(2.5, 2.5), radius=0.5, base=0.0, height=10.0)

SWARM_TARGET = np.array([0.0, 0.0, 7.5])
SWARM_CLUTTER = (
    *(Cylinder(center=(6.5 * np.cos(np.deg2rad(a)), 6.5 * np.sin(np.deg2rad(a))),
               radius=0.4, base=0.0, height=14.0) for a in (20, 95, 160, 235, 300)),
    Sphere(center=(-4.5, -6.0, 9.5), radius=0.6),
)
SWARM_FORMATION = {
    4: Formation("tetrahedron", 1.0),
    8: Formation("cube_tilted", 1.2),
    20: Formation("dodecahedron_tilted", 1.6),
    64: Formation("spread", 3.0),
}


def starts_for(n: int) -> np.ndarray:
    if n == 4:
        return FIG5_STARTS
    az = np.pi / 4 + 2 * np.pi * np.arange(n) / n
    z = 3.0 + 2.0 * (np.arange(n) % 3) / 2.0
    return np.column_stack([4 * np.sqrt(2) * np.cos(az), 4 * np.sqrt(2) * np.sin(az), z])


def swarm_starts(n: int) -> np.ndarray:
    radius = 12.0 if n > 20 else 10.0
    az = np.deg2rad(7.0) + 2 * np.pi * np.arange(n) / n
    z = 2.0 + 1.5 * (np.arange(n) % 3)
    return np.column_stack([radius * np.cos(az), radius * np.sin(az), z])


def replan(starts: np.ndarray, obstacles, rng: np.random.Generator,
           formation: Formation | None = None, target: np.ndarray = TARGET):
    formation = formation or Formation("auto", 1.0)
    vertices = formation.vertices(target, starts.shape[0])
    assignment = assign_vertices(starts, vertices, target, "cosine")
    result = plan_paths(starts, vertices[assignment], obstacles, rng)
    trajectories = [time_parameterise(p.points) for p in result.paths]
    return result, trajectories


def measure(args, master, n, label, starts, obstacles, formation, target) -> None:
    replan(starts, obstacles, np.random.default_rng(0), formation, target)  # warm caches
    times, cpu, lengths, iters, feasible = [], [], [], [], []
    for _ in range(args.repeats):
        rng = np.random.default_rng(master.integers(2**63))
        t0, c0 = time.perf_counter(), time.process_time()
        result, _ = replan(starts, obstacles, rng, formation, target)
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
        lengths.append(result.total_length)
        iters.append(result.iterations)
        feasible.append(sum(p.feasible for p in result.paths))
    ms = 1e3 * np.array(times)
    print(f"{n:>7} {label:>9} {np.median(ms):>10.2f} {np.percentile(ms, 90):>7.2f} "
          f"{1e3 * np.median(cpu):>7.2f} "
          f"{np.median(lengths):>8.2f} {min(feasible):>4}/{n:<3} {int(np.median(iters)):>6}",
          flush=True)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=30)
    parser.add_argument("--seed", type=int, default=2024)
    parser.add_argument("--sizes", default="4,8,20,64", help="hunter counts, comma-separated")
    args = parser.parse_args(argv)
    sizes = [int(s) for s in args.sizes.split(",")]
    master = np.random.default_rng(args.seed)
    print(f"{'hunters':>7} {'obstacle':>9} {'median ms':>10} {'p90 ms':>7} {'cpu ms':>7} "
          f"{'total m':>8} {'feasible':>8} {'iters':>6}")
    for n in sizes:
        if n > 20:
            continue  # a 5.66 m ring has no room for more: the swarm arena below
        for obstacles, label in (([], "none"), ([FIG6_CYLINDER], "cylinder")):
            measure(args, master, n, label, starts_for(n), obstacles,
                    Formation("auto", 1.0), TARGET)
    for n in sizes:
        formation = SWARM_FORMATION.get(n, Formation("spread", 3.0))
        for obstacles, label in (((), "free"), (SWARM_CLUTTER, "clutter")):
            measure(args, master, n, label, swarm_starts(n), obstacles, formation,
                    SWARM_TARGET)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
