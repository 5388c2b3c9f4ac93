"""The one place that imports pymavlink, forcing MAVLink 2 first.

pymavlink's mavutil speaks MAVLink 1 unless MAVLINK20 is set before its first
import; extension fields then fail to pack. Import ``mavutil``/``mavlink``
from here, never from pymavlink directly.
"""

import os
from typing import Any

os.environ.setdefault("MAVLINK20", "1")

from pymavlink import mavutil  # noqa: E402

mavutil.set_dialect("common")
mavlink = mavutil.mavlink

# pymavlink ships no type information: its message class is Any to a type checker.
MAVLinkMessage = Any

__all__ = ["MAVLinkMessage", "mavlink", "mavutil"]
