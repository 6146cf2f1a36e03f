"""Hourly weather for the annual metrics: EPW files (plain or .epw.gz) read by pvlib.

`read_weather` returns a `Weather`: per hour the direct normal and diffuse horizontal
irradiance (W/m2) and illuminance (lux), the hour's date, and the site from the file's LOCATION
line (latitude, longitude east positive, time zone in hours east of UTC, elevation). EPW hours
are hour-ending in local standard time (hour 1 covers 0:00-1:00); the sun is placed at each
hour's middle (pvlib's solar position, `Weather.sun`). Where a file has no illuminance (EPW's
missing value 999999, or zero illuminance under non-zero irradiance) it follows from the
irradiance by Perez's luminous efficacy models (`radiosity.daylight.perez.luminous_efficacy`).

`tmy3_to_epw` converts a TMY3 CSV (NREL's format, as pvlib ships them) to EPW, keeping the
fields the daylight tools read and EPW's missing-value codes elsewhere:
``python -m radiosity.daylight.weather SRC.CSV DST.epw.gz``.
"""

from __future__ import annotations

import gzip
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from radiosity.scene.errors import InputError

#: EPW's "missing" for illuminance fields
EPW_MISSING_ILLUMINANCE = 999900.0
#: the reference (non-leap) year the hours are placed in for the sun position
REFERENCE_YEAR = 2023


@dataclass(frozen=True)
class Weather:
    """Hourly weather of a site.

    month, day, hour : (h,) int64; hour 1..24, hour-ending local standard time
    dni, dhi : (h,) float64 W/m2, direct normal and diffuse horizontal irradiance
    dni_lux, dhi_lux : (h,) float64 lux, direct normal and diffuse horizontal illuminance
    latitude, longitude : degrees (east positive); timezone : hours east of UTC; elevation : m
    """

    path: Path
    name: str
    latitude: float
    longitude: float
    timezone: float
    elevation: float
    month: np.ndarray
    day: np.ndarray
    hour: np.ndarray
    dni: np.ndarray
    dhi: np.ndarray
    dni_lux: np.ndarray
    dhi_lux: np.ndarray

    @property
    def n(self) -> int:
        return len(self.hour)

    def _dates(self):
        """The hours' dates in the (non-leap) reference year; a leap day counts as 28 February."""
        import pandas as pd

        day = np.where((self.month == 2) & (self.day == 29), 28, self.day)
        return pd.to_datetime({"year": REFERENCE_YEAR, "month": self.month, "day": day})

    @property
    def day_of_year(self) -> np.ndarray:
        """(h,) 1..365 in the reference year."""
        return self._dates().dt.day_of_year.to_numpy()

    def midpoints(self):
        """pandas DatetimeIndex (UTC) of each hour's middle."""
        import pandas as pd

        local = self._dates()
        t = local + pd.to_timedelta(self.hour - 0.5, unit="h") - pd.to_timedelta(self.timezone, unit="h")
        return pd.DatetimeIndex(t).tz_localize("UTC")

    def sun(self) -> np.ndarray:
        """(h, 3) unit vectors toward the sun at each hour's middle, local frame x east, y
        north, z up (`radiosity.daylight.site.solar_position_enu` at the file's elevation)."""
        from radiosity.daylight.site import solar_position_enu

        return solar_position_enu(self.midpoints(), self.latitude, self.longitude, self.elevation)

    def occupied(self, start: float = 8.0, end: float = 18.0) -> np.ndarray:
        """(h,) bool: hours whose middle lies in [start, end) local standard time (IES LM-83's
        8:00-18:00 gives 10 hours a day)."""
        mid = self.hour - 0.5
        return (mid >= start) & (mid < end)


def read_weather(path) -> Weather:
    """Read an EPW file (``.epw`` or ``.epw.gz``). Raises InputError naming the file."""
    path = Path(path)
    if not path.is_file():
        raise InputError(path, None, "weather file not found")
    try:
        from pvlib.iotools import read_epw

        if path.name.lower().endswith(".gz"):
            with tempfile.TemporaryDirectory() as tmp:
                plain = Path(tmp) / "weather.epw"
                plain.write_bytes(gzip.decompress(path.read_bytes()))
                df, meta = read_epw(str(plain))
        else:
            df, meta = read_epw(str(path))
    except (OSError, EOFError, ValueError, KeyError, IndexError, UnicodeDecodeError) as exc:
        raise InputError(path, None, f"not a readable EPW weather file ({str(exc)[:80]})") from None
    need = ["month", "day", "hour", "dni", "dhi", "direct_normal_illuminance", "diffuse_horizontal_illuminance"]
    alias = {"direct_normal_illuminance": "dni_illum", "diffuse_horizontal_illuminance": "dhi_illum"}
    cols = {}
    for k in need:
        for name in (k, alias.get(k), k.replace("illuminance", "illum")):
            if name is not None and name in df.columns:
                cols[k] = df[name].to_numpy()
                break
        else:
            raise InputError(path, None, f"not an EPW weather file (no {k} column)")
    if len(df) < 24:
        raise InputError(path, None, f"an EPW weather file needs hourly rows, found {len(df)}")
    dni = np.clip(cols["dni"].astype(np.float64), 0.0, None)
    dhi = np.clip(cols["dhi"].astype(np.float64), 0.0, None)
    if not (np.all(np.isfinite(dni)) and np.all(np.isfinite(dhi))) or np.any(dni >= 9999) or np.any(dhi >= 9999):
        raise InputError(path, None, "direct normal or diffuse horizontal irradiance is missing (9999) in some hours")
    dni_lux = cols["direct_normal_illuminance"].astype(np.float64)
    dhi_lux = cols["diffuse_horizontal_illuminance"].astype(np.float64)
    w = Weather(path=path, name=str(meta.get("city", path.stem)), latitude=float(meta["latitude"]),
                longitude=float(meta["longitude"]), timezone=float(meta["TZ"]),
                elevation=float(meta.get("altitude", 0.0)), month=cols["month"].astype(np.int64),
                day=cols["day"].astype(np.int64), hour=cols["hour"].astype(np.int64),
                dni=dni, dhi=dhi, dni_lux=dni_lux, dhi_lux=dhi_lux)
    if not (-90 <= w.latitude <= 90 and -180 <= w.longitude <= 180):
        raise InputError(path, None, f"latitude {w.latitude} or longitude {w.longitude} is out of range")
    return _fill_illuminance(w)


def _fill_illuminance(w: Weather) -> Weather:
    """Illuminance from irradiance by Perez's efficacy where the file has none."""
    from dataclasses import replace

    from radiosity.daylight import perez

    bad_d = (w.dhi_lux >= EPW_MISSING_ILLUMINANCE) | ~np.isfinite(w.dhi_lux) | ((w.dhi_lux <= 0) & (w.dhi > 0))
    bad_b = (w.dni_lux >= EPW_MISSING_ILLUMINANCE) | ~np.isfinite(w.dni_lux) | ((w.dni_lux <= 0) & (w.dni > 0))
    if not (bad_d.any() or bad_b.any()):
        return w
    Z = perez.zenith_of(w.sun())
    eff_d, eff_b = perez.luminous_efficacy(perez.clearness(w.dni, w.dhi, Z),
                                           perez.brightness(w.dhi, Z, w.day_of_year), Z)
    return replace(w, dhi_lux=np.where(bad_d, w.dhi * eff_d, np.clip(w.dhi_lux, 0, None)),
                   dni_lux=np.where(bad_b, w.dni * eff_b, np.clip(w.dni_lux, 0, None)))


def tmy3_to_epw(src, dst) -> Path:
    """Write the TMY3 CSV ``src`` as an EPW file ``dst`` (gzip-compressed when it ends in .gz):
    the LOCATION line, dry-bulb and dew-point temperature, humidity, pressure, the irradiance
    and illuminance fields, wind and cloud cover; EPW's missing codes elsewhere. TMY3 stores
    illuminance in hundreds of lux (noon of 1 January at Greensboro: 261 W/m2 global horizontal
    next to 290, i.e. 29 klx at about 111 lm/W), EPW in lux."""
    from pvlib.iotools import read_tmy3

    df, meta = read_tmy3(str(src), map_variables=True)
    name = str(meta.get("Name", "site")).strip('"').replace(",", " ")
    head = [f"LOCATION,{name},{meta.get('State', '')},USA,TMY3,{meta['USAF']},{meta['latitude']:.3f},"
            f"{meta['longitude']:.3f},{meta['TZ']:.1f},{meta['altitude']:.1f}",
            "DESIGN CONDITIONS,0", "TYPICAL/EXTREME PERIODS,0", "GROUND TEMPERATURES,0",
            "HOLIDAYS/DAYLIGHT SAVINGS,No,0,0,0",
            f"COMMENTS 1,converted from NREL TMY3 {Path(src).name} by radiosity.daylight.weather",
            "COMMENTS 2,fields not in the TMY3 file carry EPW missing codes",
            "DATA PERIODS,1,1,Data,Sunday, 1/ 1,12/31"]
    col = {c.split(" (")[0]: c for c in df.columns}

    def get(name, default):
        c = col.get(name, name)
        return df[c].to_numpy() if c in df.columns else np.full(len(df), default)

    # the file's own date and hour-ending time (1:00..24:00), as EPW counts them
    date = df[col["Date"]].astype(str).str.split("/", expand=True).astype(int)
    hour = df[col["Time"]].astype(str).str.split(":", expand=True)[0].astype(int)
    rows = zip(date[2], date[0], date[1], hour,
               get("temp_air", 99.9), get("temp_dew", 99.9), get("relative_humidity", 999),
               get("pressure", 9999) * 100.0, get("ghi_extra", 9999), get("dni_extra", 9999),
               get("ghi", 9999), get("dni", 9999), get("dhi", 9999), get("GH illum", 9999.99) * 100.0,
               get("DN illum", 9999.99) * 100.0, get("DH illum", 9999.99) * 100.0,
               get("wind_direction", 999), get("wind_speed", 999), get("TotCld", 99), get("OpqCld", 99),
               get("albedo", 999))
    lines = [f"{y},{m},{d},{h},60,?,{ta:.1f},{td:.1f},{rh:.0f},{p:.0f},{ex:.0f},{exn:.0f},9999,"
             f"{gh:.0f},{dn:.0f},{dh:.0f},{ghl:.0f},{dnl:.0f},{dhl:.0f},9999,{wd:.0f},{ws:.1f},"
             f"{tc:.0f},{oc:.0f},9999,99999,9,999999999,999,0.999,999,99,{al:.2f},999,99"
             for y, m, d, h, ta, td, rh, p, ex, exn, gh, dn, dh, ghl, dnl, dhl, wd, ws, tc, oc, al in rows]
    text = "\n".join(head + lines) + "\n"
    from raytrace.atomic import atomic_write

    dst = Path(dst)
    data = text.encode()
    data = gzip.compress(data, 9) if dst.name.lower().endswith(".gz") else data
    return atomic_write(dst, lambda tmp: Path(tmp).write_bytes(data))


if __name__ == "__main__":  # pragma: no cover - a conversion tool
    import sys

    if len(sys.argv) != 3:
        sys.exit("usage: python -m radiosity.daylight.weather SRC_TMY3.CSV DST.epw[.gz]")
    print(tmy3_to_epw(sys.argv[1], sys.argv[2]))
