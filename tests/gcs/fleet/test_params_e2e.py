"""Parameters through the Fleet against a real vehicle: PX4 byte-wise INT32, verified sets."""

from __future__ import annotations

import asyncio
import struct

import pytest

from gcs.fleet import Fleet, ParamError, ParamType
from gcs.fleet.params import decode_param, encode_param

SPEED = 4.0
pytestmark = pytest.mark.timeout(60)


def test_bytewise_encoding_puts_the_integer_bytes_in_the_float():
    raw = encode_param(4, ParamType.INT32)
    assert struct.pack("<f", raw) == struct.pack("<i", 4)
    assert decode_param(raw, ParamType.INT32) == 4
    assert decode_param(encode_param(-7, ParamType.INT32), ParamType.INT32) == -7
    assert decode_param(encode_param(200, ParamType.UINT8), ParamType.UINT8) == 200
    assert encode_param(1.25, ParamType.REAL32) == 1.25
    with pytest.raises(ValueError):
        encode_param(2.5, ParamType.INT32)
    with pytest.raises(ValueError):
        encode_param(float("nan"), ParamType.REAL32)


async def test_get_set_round_trips_and_refusals(processes):
    processes.vehicle(20, SPEED, None, None, "--no-world")
    async with Fleet(count=1, first_instance=20, speed_factor=SPEED) as fleet:
        await fleet.wait_connected(15.0, ready=False)
        v = fleet[21]

        p = await v.get_param("MPC_XY_P")
        assert p.type == ParamType.REAL32 and p.value == pytest.approx(0.95)
        assert p.name == "MPC_XY_P" and p.count > 10 and 0 <= p.index < p.count
        assert (await v.set_param("MPC_XY_P", 1.25)).value == 1.25
        assert (await v.get_param("MPC_XY_P")).value == 1.25

        i = await v.get_param("COM_OBL_RC_ACT")
        assert i.type == ParamType.INT32 and i.value == 0 and isinstance(i.value, int)
        stored = await v.set_param("COM_OBL_RC_ACT", 4)
        assert stored.value == 4 and stored.type == ParamType.INT32
        assert (await v.get_param("COM_OBL_RC_ACT")).value == 4
        assert (await v.get_param("MAV_SYS_ID")).value == 21

        # Out of range: the vehicle keeps the old value, the fleet says so.
        with pytest.raises(ParamError, match=r"vehicle 21: parameter MPC_XY_P: .*kept 1.25"):
            await v.set_param("MPC_XY_P", 5.0)
        assert (await v.get_param("MPC_XY_P")).value == 1.25
        with pytest.raises(ParamError, match="COM_OBL_RC_ACT"):
            await v.set_param("COM_OBL_RC_ACT", 9)
        with pytest.raises(ParamError, match="integer"):
            await v.set_param("COM_OBL_RC_ACT", 2.5)
        assert (await v.get_param("COM_OBL_RC_ACT")).value == 4
        assert any("refused" in t.text for t in v.state.status_texts)

        # Several reads at once each get their own answer.
        names = ["MPC_Z_P", "MC_ROLL_P", "BAT1_N_CELLS", "GF_ACTION", "MIS_TAKEOFF_ALT"]
        values = await asyncio.gather(*(v.get_param(n) for n in names))
        assert [p.name for p in values] == names
        assert [p.value for p in values] == pytest.approx([1.0, 4.0, 4, 2, 2.5])

        with pytest.raises(ParamError, match="no PARAM_VALUE"):
            await v.get_param("NO_SUCH_PARAM")
