"""`uav-hunt compare`: rows, files, determinism across worker counts (in-process, small)."""

from __future__ import annotations

import json

import pytest

from mission.analysis.compare import aggregate, run_compare
from mission.analysis.report import COMPARE_KEYS, TABLE_COLUMNS, format_table
from mission.cli import main

EXPECTED_KEYS = {
    "scenario",
    "strategy",
    "runs",
    "captured",
    "capture_time_s_mean",
    "capture_time_s_sd",
    "total_path_length_m_mean",
    "total_path_length_m_sd",
    "lower_bound_m",
    "length_over_bound_mean",
    "capture_time_bound_s",
    "min_separation_m_min",
    "collisions",
    "rms_jerk_m_s3_mean",
    "late_ticks",
    "paper_total_path_length_m",
}


def _markdown_rows(text: str) -> list[list[str]]:
    lines = text.strip().splitlines()
    header = [c.strip() for c in lines[0].strip("|").split("|")]
    assert header == [h for h, _ in TABLE_COLUMNS]
    return [[c.strip() for c in line.strip("|").split("|")] for line in lines[2:]]


def _as_value(cell: str, like):
    if cell == "-":
        return None
    if isinstance(like, bool) or like in ("yes", "no"):
        return cell == "yes"
    if isinstance(like, int):
        return int(cell)
    if isinstance(like, float):
        return float(cell)
    return cell


@pytest.fixture(scope="module")
def compared(tmp_path_factory):
    out1 = tmp_path_factory.mktemp("compare1")
    out2 = tmp_path_factory.mktemp("compare2")
    args = (["fig4", "fig5"], ["pso", "flocking"], 2)
    rows1 = run_compare(*args, out1, jobs=1, progress=False, plots=False)
    rows2 = run_compare(*args, out2, jobs=2, progress=False, plots=False)
    return out1, rows1, rows2


def test_compare_writes_the_three_files_with_exactly_the_keys(compared):
    out, rows, _ = compared
    for name in ("compare.json", "compare.md", "compare.png"):
        assert (out / name).is_file() and (out / name).stat().st_size > 0
    assert (out / "compare.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    back = json.loads((out / "compare.json").read_text())
    assert back == rows
    assert [(r["scenario"], r["strategy"]) for r in back] == [
        ("fig4", "pso"),
        ("fig4", "flocking"),
        ("fig5", "pso"),
        ("fig5", "flocking"),
    ]
    for r in back:
        assert set(r) == EXPECTED_KEYS and tuple(r) == COMPARE_KEYS
        assert r["runs"] == 2 and r["captured"] == 2 and r["collisions"] == 0
        assert r["capture_time_s_mean"] > r["capture_time_bound_s"] > 0
        # the bound is the flight to the vertices; capture counts hunters within the 0.3 m
        # radius, so four hunters may stop up to 1.2 m short of it (fig4 PSO: 0.983)
        slack = 4 * 0.3 / r["lower_bound_m"]
        assert 1.0 - slack <= r["length_over_bound_mean"] < 1.1
        assert r["rms_jerk_m_s3_mean"] > 0
        assert r["late_ticks"] == 0  # lockstep: the clock waits for the GCS
    assert back[0]["paper_total_path_length_m"] == 26.30  # fig4 pso
    assert back[1]["paper_total_path_length_m"] == 36.00  # fig4 flocking
    assert back[3]["paper_total_path_length_m"] is None  # fig5 flocking: not in the paper
    assert back[0]["lower_bound_m"] == pytest.approx(17.44, abs=0.1)
    assert back[0]["capture_time_bound_s"] == pytest.approx(2.87, abs=0.05)
    # each run kept its own folder with report and CSV
    for sc in ("fig4", "fig5"):
        for st in ("pso", "flocking"):
            for seed in (1, 2):
                run = out / sc / st / f"seed-{seed}"
                assert (run / "report.json").is_file() and (run / "trajectories.csv").is_file()
                assert json.loads((run / "report.json").read_text())["seed"] == seed


def test_markdown_numbers_equal_the_json(compared):
    out, rows, _ = compared
    table = _markdown_rows((out / "compare.md").read_text())
    assert len(table) == len(rows)
    for cells, row in zip(table, rows, strict=True):
        for cell, (_, key) in zip(cells, TABLE_COLUMNS, strict=True):
            assert _as_value(cell, row[key]) == row[key], key


def test_two_jobs_give_the_rows_of_one(compared):
    _, rows1, rows2 = compared
    assert rows1 == rows2


def test_text_table_is_the_same_table():
    rows = aggregate(
        [
            {"scenario": "fig4", "strategy": "pso", "captured": True, "capture_time_s": 4.0,
             "total_path_length_m": 18.0, "lower_bound_m": 17.44, "capture_time_bound_s": 2.87,
             "min_separation_m": 2.5, "collisions": 0, "rms_jerk_m_s3": 3.0},
            {"scenario": "fig4", "strategy": "pso", "captured": False, "capture_time_s": None,
             "total_path_length_m": 20.0, "lower_bound_m": 17.44, "capture_time_bound_s": 2.87,
             "min_separation_m": 2.0, "collisions": 1, "rms_jerk_m_s3": 5.0,
             "late_ticks": 3},
        ]
    )
    (row,) = rows
    assert row["runs"] == 2 and row["captured"] == 1 and row["collisions"] == 1
    assert row["capture_time_s_mean"] == 4.0 and row["capture_time_s_sd"] == 0.0
    assert row["total_path_length_m_mean"] == 19.0
    assert row["total_path_length_m_sd"] == pytest.approx(1.414, abs=1e-12)
    assert row["length_over_bound_mean"] == round((18 / 17.44 + 20 / 17.44) / 2, 3)
    assert row["min_separation_m_min"] == 2.0 and row["rms_jerk_m_s3_mean"] == 4.0
    assert row["late_ticks"] == 3  # summed; a report without the key counts none
    assert row["paper_total_path_length_m"] == 26.30
    text = format_table(rows).splitlines()
    assert text[2].split() == [
        "fig4", "pso", "2", "1", "4.000", "0.000", "19.000", "1.414", "17.440",
        f"{row['length_over_bound_mean']:.3f}", "2.870", "2.000", "1", "4.000", "3",
        "26.300",
    ]


def test_compare_rejects_bad_arguments(capsys):
    assert main(["compare", "fig4", "--strategies", "pso,nope", "--inprocess"]) == 2
    assert "unknown nope" in capsys.readouterr().err
    assert main(["compare", "fig4", "--seeds", "0", "--inprocess"]) == 2
    assert main(["compare", "fig4", "--jobs", "0", "--inprocess"]) == 2


def test_speed_reaches_every_run_and_is_kept_over_the_attitude_cap(tmp_path):
    # SITL comparisons at the speed the machine holds (a loaded one: the GCS's ticks come
    # late, the report's late_ticks say so); --speed 2 flies every run at 2
    from mission.analysis.compare import load_run_scenario, plan_runs
    from mission.run import ATTITUDE_MAX_SPEED

    specs = plan_runs(["fig5", "fig6"], ["pso"], 2, tmp_path, mode="sitl", speed=2.0)
    assert [load_run_scenario(s).speed_factor for s in specs] == [2.0] * 4
    assert load_run_scenario(plan_runs(["fig5"], ["pso"], 1, tmp_path)[0]).speed_factor == 4.0
    fast = plan_runs(["fig5"], ["pso"], 1, tmp_path, mode="sitl", control="attitude",
                     speed=ATTITUDE_MAX_SPEED + 2)[0]
    assert load_run_scenario(fast).speed_factor == ATTITUDE_MAX_SPEED + 2  # asked for: kept
    capped = plan_runs(["fig5"], ["pso"], 1, tmp_path, mode="sitl", control="attitude")[0]
    assert load_run_scenario(capped).speed_factor == ATTITUDE_MAX_SPEED


def test_compare_rejects_a_bad_speed(capsys):
    with pytest.raises(SystemExit) as info:  # argparse: usage and exit code 2
        main(["compare", "fig4", "--speed", "0", "--inprocess"])
    assert info.value.code == 2
    assert "--speed: must be in 0.05..100, got 0" in capsys.readouterr().err
