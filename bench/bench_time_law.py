"""Benchmark the PSO strategy's time law: smoothness (RMS jerk) against capture time.

Run: ``python bench/bench_time_law.py`` (options: ``--laws`` (default
s1.0,s1.1,s1.2,s1.3,m0.8,m1.0,m1.2,m1.4), ``--seeds`` (default 5), ``--figures``,
``--jobs`` (default 2), ``--control position|attitude``).

In-process runs of Figs. 4-7: the PSO strategy with each time law (``sK``: the S-curve at
``time_scaling`` K, ``time_law = "s_curve"``; ``mE``: the minimum-jerk law lasting the
time-optimal flight plus ``min_jerk_extra_s`` E; set through ``[strategy.params]``,
:class:`gcs.hunt.pso_strategy.PSOStrategyConfig`) and the two baselines once, all on the
same seeds. Prints, per figure and law, the mean capture
time over the capture-time bound, the length over the lower bound and the RMS jerk; the
baselines' rows give the jerk the issue's smoothness aim compares with, and ``aims``
marks a PSO row whose capture is within 1.3 x the bound (1.2 x on Fig. 7, the moving
target) and whose jerk is at most each baseline's (``f`` flocking, ``s`` sliding mode).
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from mission.run import RunOptions, execute_run  # noqa: E402
from mission.scenario import find_scenario, load_scenario  # noqa: E402

CAPTURE_AIM = {"fig7": 1.2}  # else 1.3 x the capture-time bound


def law_params(law: str) -> dict[str, float | str]:
    """The ``[strategy.params]`` of a ``--laws`` entry (module docstring)."""
    kind, value = law[:1], float(law[1:])
    if kind == "s":
        return {"time_law": "s_curve", "time_scaling": value}
    if kind == "m":
        return {"time_law": "min_jerk", "min_jerk_extra_s": value, "time_scaling": 1.0}
    raise ValueError(f"a time law is sK or mE, got {law!r}")


def fly(job: tuple[str, str, str | None, int, str, Path]) -> dict[str, Any]:
    figure, strategy, law, seed, control, out = job
    sc = load_scenario(find_scenario(figure)).with_overrides(strategy=strategy, seed=seed)
    if law is not None:
        params = dict(sc.strategy.params, **law_params(law))
        sc = dataclasses.replace(sc, strategy=dataclasses.replace(sc.strategy, params=params))
    options = RunOptions(out_dir=out, mode="inprocess", control=control, plots=False,
                         progress=False)
    return execute_run(sc, options)


def summary(reports: list[dict[str, Any]]) -> dict[str, float]:
    def mean(key: str) -> float:
        return statistics.fmean(float(r[key]) for r in reports)

    captured = [r for r in reports if r["capture_time_s"] is not None]
    return {
        "captured": len(captured),
        "capture_over_bound": statistics.fmean(
            r["capture_time_s"] / r["capture_time_bound_s"] for r in captured
        ) if captured else float("nan"),
        "capture_s": statistics.fmean(r["capture_time_s"] for r in captured)
        if captured else float("nan"),
        "length_over_bound": statistics.fmean(
            r["total_path_length_m"] / r["lower_bound_m"] for r in reports
        ),
        "rms_jerk": mean("rms_jerk_m_s3"),
        "collisions": sum(int(r["collisions"]) for r in reports),
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--laws", default="s1.0,s1.1,s1.2,s1.3,m0.8,m1.0,m1.2,m1.4")
    p.add_argument("--seeds", type=int, default=5)
    p.add_argument("--figures", default="fig4,fig5,fig6,fig7")
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--control", choices=("position", "attitude"), default="position")
    args = p.parse_args(argv)
    out = Path(tempfile.mkdtemp(prefix="bench_time_law-"))
    laws = args.laws.split(",")
    for law in laws:
        law_params(law)
    figures = args.figures.split(",")
    rows: list[tuple[str, str, str | None]] = [
        (f, s, None) for f in figures for s in ("flocking", "sliding_mode")
    ] + [(f, "pso", k) for f in figures for k in laws]
    jobs = [
        (f, s, k, seed, args.control, out / f"{f}-{s}-{k}-{seed}")
        for f, s, k in rows for seed in range(1, args.seeds + 1)
    ]
    t0 = time.perf_counter()
    with ProcessPoolExecutor(args.jobs) as pool:
        reports = list(pool.map(fly, jobs))
    wall = time.perf_counter() - t0
    by_row: dict[tuple[str, str, str | None], list[dict[str, Any]]] = {}
    for job, report in zip(jobs, reports, strict=True):
        by_row.setdefault(job[:3], []).append(report)
    print(f"{args.control} control, in-process, {args.seeds} seeds, {len(jobs)} runs in "
          f"{wall:.0f} s (jobs {args.jobs})")
    print(f"{'figure':6} {'strategy':13} {'law':>5} {'captured':>8} {'capture s':>9} "
          f"{'cap/bound':>9} {'len/bound':>9} {'rms jerk':>8} {'coll':>4}  aims")
    for f in figures:
        base = {s: summary(by_row[(f, s, None)]) for s in ("flocking", "sliding_mode")}
        for s, k in [("flocking", None), ("sliding_mode", None)] + [("pso", k) for k in laws]:
            m = base[s] if k is None else summary(by_row[(f, s, k)])
            aims = ""
            if k is not None:
                in_time = m["capture_over_bound"] <= CAPTURE_AIM.get(f, 1.3)
                smoother = "".join(c for c, b in (("f", "flocking"), ("s", "sliding_mode"))
                                   if m["rms_jerk"] <= base[b]["rms_jerk"])
                aims = ("time " if in_time else "late ") + (smoother or "-")
            print(f"{f:6} {s:13} {k or '':>5} {m['captured']:>8} "
                  f"{m['capture_s']:>9.2f} {m['capture_over_bound']:>9.3f} "
                  f"{m['length_over_bound']:>9.3f} {m['rms_jerk']:>8.2f} "
                  f"{m['collisions']:>4}  {aims}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
