"""The operator's move_target payload (protocol.gcs_state) and its key."""

import pytest

from protocol import keys
from protocol.gcs_state import MoveTarget, decode_move_target, encode_move_target
from protocol.payloads import PayloadError


def test_move_target_round_trip_and_key():
    data = encode_move_target(MoveTarget((1, 2.5, 7)))
    assert data == b'{"schema":"uav-hunt/move-target","v":1,"position":[1.0,2.5,7.0]}'
    assert decode_move_target(data) == MoveTarget((1.0, 2.5, 7.0))
    assert keys.world_control_key("fig5", "move_target") == "hunt/fig5/world/control/move_target"


@pytest.mark.parametrize(
    "data",
    [
        b"not json",
        b"[1, 2, 3]",
        b'{"schema":"uav-hunt/target","v":1,"position":[1,2,3]}',
        b'{"schema":"uav-hunt/move-target","v":2,"position":[1,2,3]}',
        b'{"schema":"uav-hunt/move-target","v":1,"position":[1,2]}',
        b'{"schema":"uav-hunt/move-target","v":1,"position":[1,"a",3]}',
        b'{"schema":"uav-hunt/move-target","v":1,"position":[1,true,3]}',
        b'{"schema":"uav-hunt/move-target","v":1}',
    ],
)
def test_bad_move_target_payloads_are_payload_errors(data):
    with pytest.raises(PayloadError):
        decode_move_target(data)


def test_non_finite_position_refused():
    with pytest.raises(PayloadError):
        MoveTarget((float("nan"), 0.0, 1.0))
