"""Local tangent-plane projection around a geodetic origin (as PX4's MapProjection).

Azimuthal equidistant projection on a sphere of radius 6371 km; x north, y
east in metres. Used on both ends of the MAVLink boundary so the emulator's
GLOBAL_POSITION_INT and the GCS's world frame agree to the millimetre.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

EARTH_RADIUS_M = 6371000.0


@dataclass(frozen=True)
class GeoOrigin:
    """The geodetic origin of the local frame: latitude, longitude (degrees), altitude (m)."""

    lat_deg: float
    lon_deg: float
    alt_m: float

    def project(self, lat_deg: float, lon_deg: float) -> tuple[float, float]:
        """(north, east) metres of a point from this origin."""
        lat0, lon0 = math.radians(self.lat_deg), math.radians(self.lon_deg)
        lat, lon = math.radians(lat_deg), math.radians(lon_deg)
        sin0, cos0 = math.sin(lat0), math.cos(lat0)
        sin_lat, cos_lat = math.sin(lat), math.cos(lat)
        cos_dlon = math.cos(lon - lon0)
        arg = max(-1.0, min(1.0, sin0 * sin_lat + cos0 * cos_lat * cos_dlon))
        c = math.acos(arg)
        k = c / math.sin(c) if abs(c) > 1e-12 else 1.0
        north = k * (cos0 * sin_lat - sin0 * cos_lat * cos_dlon) * EARTH_RADIUS_M
        east = k * cos_lat * math.sin(lon - lon0) * EARTH_RADIUS_M
        return north, east

    def reproject(self, north: float, east: float) -> tuple[float, float]:
        """(lat, lon) degrees of a point (north, east) metres from this origin."""
        lat0, lon0 = math.radians(self.lat_deg), math.radians(self.lon_deg)
        sin0, cos0 = math.sin(lat0), math.cos(lat0)
        x, y = north / EARTH_RADIUS_M, east / EARTH_RADIUS_M
        c = math.hypot(x, y)
        if c < 1e-15:
            return self.lat_deg, self.lon_deg
        sin_c, cos_c = math.sin(c), math.cos(c)
        lat = math.asin(cos_c * sin0 + x * sin_c * cos0 / c)
        lon = lon0 + math.atan2(y * sin_c, c * cos0 * cos_c - x * sin0 * sin_c)
        return math.degrees(lat), math.degrees(lon)


def parse_origin(text: str) -> GeoOrigin:
    """'lat,lon,alt' -> GeoOrigin; ValueError with the reason otherwise."""
    parts = [p.strip() for p in text.split(",")]
    if len(parts) != 3:
        raise ValueError(f"expected lat,lon,alt, got {text!r}")
    lat, lon, alt = (float(p) for p in parts)
    if not (-90.0 < lat < 90.0 and -180.0 <= lon <= 180.0 and math.isfinite(alt)):
        raise ValueError(f"origin out of range: {text!r}")
    return GeoOrigin(lat, lon, alt)
