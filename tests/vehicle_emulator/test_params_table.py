"""The parameter table: PX4's size, MAVLink's name limit, consistent ranges, PX4 defaults."""

import pytest

from vehicle_emulator.params import INT32, REAL32, SPECS, ParamError, ParamStore

BY_NAME = {s.name: s for s in SPECS}


def test_several_hundred_parameters():
    assert len(SPECS) >= 300


def test_names_unique_and_fit_mavlink():
    names = [s.name for s in SPECS]
    assert len(names) == len(set(names))
    for name in names:
        assert 0 < len(name) <= 16, name  # PARAM_VALUE.param_id is char[16]
        assert name == name.upper() and name.isascii(), name


def test_types_and_defaults_within_range():
    for s in SPECS:
        assert s.type in (INT32, REAL32), s.name
        assert s.minimum <= s.default <= s.maximum, s.name
        if s.type == INT32:
            assert float(s.default).is_integer(), s.name
            assert -(2**31) <= s.default < 2**31, s.name


# Defaults as PX4's parameter reference gives them (PX4-Autopilot
# docs/en/advanced_config/parameter_reference.md and the parameter definitions).
@pytest.mark.parametrize(
    ("name", "default", "type_"),
    [
        ("MPC_XY_VEL_MAX", 12.0, REAL32),
        ("MPC_JERK_AUTO", 4.0, REAL32),
        ("MPC_TILTMAX_LND", 12.0, REAL32),
        ("MPC_ACC_UP_MAX", 4.0, REAL32),
        ("MC_YAW_TQ_CUTOFF", 2.0, REAL32),
        ("LNDMC_XY_VEL_MAX", 1.5, REAL32),
        ("COM_ARM_MAG_ANG", 60, INT32),
        ("COM_FLTMODE_BOOT", 4, INT32),
        ("CBRK_USB_CHK", 197848, INT32),
        ("CBRK_IO_SAFETY", 22027, INT32),
        ("EKF2_GPS_CHECK", 2047, INT32),
        ("EKF2_GPS_CTRL", 7, INT32),
        ("EKF2_HDG_GATE", 2.6, REAL32),
        ("TRIG_INTERFACE", 4, INT32),
    ],
)
def test_px4_defaults(name, default, type_):
    spec = BY_NAME[name]
    assert spec.type == type_
    assert spec.default == pytest.approx(default)


def test_store_holds_every_parameter_at_its_default():
    store = ParamStore()
    assert len(store) == len(SPECS)
    for s in SPECS:
        assert store[s.name] == s.default


def test_set_outside_range_refused():
    store = ParamStore()
    with pytest.raises(ParamError):
        store.set("COM_ARM_MAG_ANG", 181)
    assert store["COM_ARM_MAG_ANG"] == 60
    assert store.set("COM_ARM_MAG_ANG", 90) == 90
