"""Fig. 5 over lossy links: how many SITL runs capture at 20 % loss both ways, and at
5 % loss with 100 ms jitter, through the tests' UDP loss/jitter proxy.

    python bench/bench_loss.py [--runs 10]

Prints, per condition, the runs captured, the loss the proxy really applied, and the
median wall time per run. Run it alone: it binds PX4 SITL's ports.
"""

from __future__ import annotations

import argparse
import asyncio
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from mission import api  # noqa: E402
from mission.errors import MissionError  # noqa: E402
from mission.scenario import find_scenario, load_scenario  # noqa: E402
from tests.udp_proxy import LossyProxy  # noqa: E402

CONDITIONS = (("20 % loss both ways", 0.20, 0.0), ("5 % loss, 100 ms jitter", 0.05, 0.1))


async def one(loss: float, jitter: float, seed: int, out: Path) -> tuple[bool, float]:
    scenario = load_scenario(find_scenario("fig5"))
    async with LossyProxy(4, gcs_base_port=24540, loss=loss, jitter_s=jitter, seed=seed) as px:
        try:
            async with api.connect(
                scenario, mode="sitl", out_dir=out, connections=px.gcs_connections, plots=False
            ) as m:
                await m.takeoff()
                await m.fly_to_starts()
                captured = await m.hunt()
                await m.land()
        except MissionError as e:
            print(f"    seed {seed}: {e}", file=sys.stderr)
            return False, px.loss_seen()
        return captured, px.loss_seen()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=10)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        for label, loss, jitter in CONDITIONS:
            ok, seen, walls = 0, [], []
            for seed in range(args.runs):
                t0 = time.monotonic()
                captured, applied = asyncio.run(one(loss, jitter, seed, Path(tmp) / f"{seed}"))
                walls.append(time.monotonic() - t0)
                ok += captured
                seen.append(applied)
            print(
                f"{label}: {ok}/{args.runs} captured; loss applied "
                f"{100 * statistics.mean(seen):.1f} %; median wall {statistics.median(walls):.1f} s"
                " per run"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
