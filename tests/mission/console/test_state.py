"""What the console shows, from backend looks: rows, warnings, path and separation so far."""

import numpy as np

from mission.analysis.recording import Recording
from mission.backends.contract import VehicleStatus
from mission.console.state import Tracker, vehicle_rows
from mission.console.widgets import row_cells
from protocol.payloads import VehicleTruth
from protocol.px4 import FlightMode


def status(sysid, pos, *, linked=True, age=0.2, armed=True, landed="in_air", batt=0.9):
    return VehicleStatus(sysid, linked, age, FlightMode.OFFBOARD, armed, landed,
                         np.array(pos, float), np.array([3.0, 4.0, 0.0]), batt)


def test_rows_carry_distance_to_vertex_and_warnings():
    st = {1: status(1, [1, 1, 9]), 2: status(2, [0, 0, 5], linked=False, age=4.0, batt=0.1)}
    truth = {2: VehicleTruth(t=1.0, sysid=2, position=(0, 0, 5), collisions=2)}
    rows = vehicle_rows(st, {1: np.array([1.0, 1.0, 10.0])}, truth, picture_stale=False)
    assert [r.sysid for r in rows] == [1, 2]
    assert rows[0].link == "ok" and rows[0].vertex_distance == 1.0 and rows[0].speed == 5.0
    assert rows[0].warnings == ()
    assert rows[1].link == "LOST" and rows[1].vertex_distance is None
    assert rows[1].warnings == ("link lost", "collision x2", "battery low")
    cells = row_cells(rows[0])
    assert cells[3] == "Offboard" and cells[6] == "   1.0    1.0   9.0" and cells[9] == "1.00"
    assert str(row_cells(rows[1])[11]) == "link lost, collision x2, battery low"


def test_tracker_counts_hunt_path_and_min_separation_from_the_recording():
    rec = Recording([1, 2], capacity=8)
    modes = ["offboard", "offboard"]
    nan = np.full((2, 3), np.nan)
    v = np.zeros((2, 3))
    rec.append(0.0, "approach", np.array([[0, 0, 1], [5, 0, 1.0]]), v, nan, modes, None)
    rec.append(0.1, "hunt", np.array([[0, 0, 1], [5, 0, 1.0]]), v, nan, modes, None)
    rec.append(0.2, "hunt", np.array([[1, 0, 1], [4, 0, 1.0]]), v, nan, modes, None)
    rec.append(0.3, "hunt", np.array([[1, 0, 2], [4, 0, 1.0]]), v, nan, modes, None)
    tr = Tracker((1, 2))
    tr.observe_recording(rec)
    assert tr.path_m == 3.0  # 1 + 1 (first step) + 1 (climb); the approach is not counted
    assert tr.min_separation_m == 3.0  # at t = 0.2 (then sqrt(10))
    tr.observe_recording(rec)  # nothing new: nothing counted twice
    assert tr.path_m == 3.0
    assert len(tr.trails[1]) == 3  # (0,0,1), (1,0,1), (1,0,2)
