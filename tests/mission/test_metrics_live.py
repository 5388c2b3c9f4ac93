"""Capture counts the hunters that are flying on: a hunter whose link is lost (its
process died, its radio went quiet) is recorded as not live and does not block capture."""

from __future__ import annotations

import numpy as np
import pytest

from mission.analysis.metrics import compute_metrics
from mission.analysis.recording import Recording
from mission.scenario import scenario_from_dict


def _scenario():
    homes = [[0.0, 0.0], [3.0, 0.0]]
    return scenario_from_dict(
        {
            "name": "live",
            "arena": {"bounds": {"lower": [-20, -20, 0], "upper": [20, 20, 20]}},
            "vehicles": {"count": 2, "homes": homes, "starts": [[0, 0, 2], [3, 0, 2]]},
            "target": {"motion": "static", "position": [0, 10, 5]},
            "formation": {"shape": "spread"},
            "capture": {"radius": 0.3, "hold_s": 1.0},
        },
        "live.toml",
    )


def _run(lost_from: float | None) -> Recording:
    """Hunter 1 sits on its vertex from t = 1 s; hunter 2 never gets there (it is 2 m
    off, e.g. frozen where its link died), lost from ``lost_from`` on."""
    sc = _scenario()
    rec = Recording.from_scenario(sc)
    rec.mark_hunt_start(0.0)
    vertices = np.array([[0.0, 9.0, 5.0], [1.0, 10.0, 5.0]])
    for k in range(61):
        t = 0.1 * k
        p1 = vertices[0] + (np.array([0.0, -1.0, 0.0]) if t < 1.0 else 0.0)
        p2 = vertices[1] + np.array([2.0, 0.0, 0.0])
        live = [True, lost_from is None or t < lost_from - 1e-9]
        rec.append(t, "hunt", np.array([p1, p2]), None, vertices, None, None, live)
    return rec


def test_a_lost_hunter_does_not_block_capture():
    m = compute_metrics(_run(lost_from=2.0), _scenario())
    assert m.captured
    # Hunter 1 is within from t = 1.0; hunter 2 counts until it is lost at 2.0: the hold
    # window opens at 2.0 and closes 1 s later.
    assert m.capture_began_s == pytest.approx(2.0, abs=1e-9)
    assert m.capture_time_s == pytest.approx(3.0, abs=1e-9)


def test_a_live_hunter_off_its_vertex_still_blocks_capture():
    assert not compute_metrics(_run(lost_from=None), _scenario()).captured


def test_nobody_live_is_no_capture():
    sc = _scenario()
    rec = Recording.from_scenario(sc)
    rec.mark_hunt_start(0.0)
    v = np.zeros((2, 3))
    for k in range(30):
        rec.append(0.1 * k, "hunt", v, None, v, None, None, [False, False])
    assert not compute_metrics(rec, sc).captured


def test_live_defaults_to_every_hunter_and_checks_its_shape():
    rec = Recording.from_scenario(_scenario())
    rec.append(0.0, "hunt", np.zeros((2, 3)))
    assert rec.live.tolist() == [[True, True]]
    with pytest.raises(ValueError, match="live"):
        rec.append(0.1, "hunt", np.zeros((2, 3)), live=[True])
