"""Benchmark the comparison: strategies x figures x seeds in-process, in parallel workers.

Run: ``python bench/bench_compare.py`` (options: ``--jobs`` (default 2), ``--seeds``
(default 5), ``--strategies``, ``--figures``, ``--out``, ``--montecarlo N``: also time an
N-seed Fig. 6 Monte-Carlo of the proposed method, ``--no-plots``).

Default: 3 strategies x Figs. 4-7 x 5 seeds = 60 runs with ``--jobs 2``, through
:func:`mission.analysis.compare.run_compare` (the code of ``uav-hunt compare``: every run
writes its folder with report, CSV and plots). Prints the comparison table, the wall time
and the runs per minute; with ``--montecarlo`` the same for the Monte-Carlo (its per-run
plots are skipped: only the numbers are wanted).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from mission.analysis.compare import run_compare  # noqa: E402
from mission.analysis.report import format_table  # noqa: E402


def timed(label: str, **kwargs) -> list[dict]:
    t0 = time.perf_counter()
    rows = run_compare(**kwargs)
    wall = time.perf_counter() - t0
    runs = sum(r["runs"] for r in rows)
    print(format_table(rows))
    print(
        f"{label}: {runs} runs, jobs {kwargs.get('jobs')}: wall {wall:.1f} s, "
        f"{60.0 * runs / wall:.1f} runs/min, {wall / runs:.2f} s per run\n",
        flush=True,
    )
    return rows


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--seeds", type=int, default=5)
    p.add_argument("--strategies", default="pso,flocking,sliding_mode")
    p.add_argument("--figures", default="fig4,fig5,fig6,fig7")
    p.add_argument("--montecarlo", type=int, default=0, metavar="N")
    p.add_argument("--no-plots", action="store_true")
    p.add_argument("--out", type=Path)
    args = p.parse_args(argv)
    out = args.out or Path(tempfile.mkdtemp(prefix="bench_compare-"))
    timed(
        "comparison",
        scenarios=args.figures.split(","),
        strategies=args.strategies.split(","),
        seeds=args.seeds,
        out=out / "compare",
        jobs=args.jobs,
        progress=False,
        plots=not args.no_plots,
    )
    if args.montecarlo:
        timed(
            f"Monte-Carlo fig6 pso x {args.montecarlo} seeds",
            scenarios=["fig6"],
            strategies=["pso"],
            seeds=args.montecarlo,
            out=out / "montecarlo",
            jobs=args.jobs,
            progress=False,
            plots=False,
        )
    print(f"runs in {out}/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
