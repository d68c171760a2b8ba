"""Sensor-agnostic spherical projection of a scan into a range image.

Row ``v`` grows downward from the upper elevation limit, column ``u`` grows with azimuth
``atan2(y, x)`` from -pi (``u = 0``) to +pi, so a rotation of the scan by ``+yaw`` about z
shifts the image by ``+yaw / (2 pi) * W`` columns (circularly). Ranges are metres, angles
degrees in the configs. The projection comes from a sensor config (``configs/sensor/*.yaml``),
from explicit numbers, or is inferred from a scan's elevation angles (``sensor=auto``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from dlc.errors import ConfigError, DataError

# Key aliases accepted from sensor configs (first match wins).
_ROW_KEYS = ("rows", "beams", "channels", "n_beams", "num_beams", "lasers")
_UP_KEYS = ("fov_up_deg", "fov_up", "elevation_max_deg", "max_elevation_deg", "vfov_max_deg")
_DOWN_KEYS = ("fov_down_deg", "fov_down", "elevation_min_deg", "min_elevation_deg", "vfov_min_deg")
_RANGE_KEYS = ("max_range", "max_range_m", "range_max")
#: :attr:`RangeProjection.pixel_return` options
PIXEL_RETURNS = ("closest", "supported")


def _pick(cfg: Mapping[str, Any], keys: tuple[str, ...], default: Any = None) -> Any:
    for key in keys:
        if key in cfg and cfg[key] is not None:
            return cfg[key]
    return default


@dataclass(frozen=True)
class RangeProjection:
    """A spherical projection grid.

    Attributes:
        rows, cols: image size in pixels.
        fov_up_deg, fov_down_deg: elevation of the top and bottom image edges (degrees).
        max_range: returns beyond this range (metres) are dropped.
        min_range: returns closer than this (metres, the ego vehicle) are dropped.
        pixel_return: which of the returns falling into one pixel it shows. ``closest``: the
            nearest. ``supported``: the nearest return that lies on a surface, the nearest
            where none does. A return lies on a surface when another ray of the same pixel
            agrees with its range within ``support_m + support_frac x range``, or when its
            nearest neighbour in the scan is within ``support_spacing`` times the scan's
            median neighbour spacing (an angle) times its range: the next firing along a
            pole or an edge. A snowflake or a stray echo is one ray with no neighbour: in
            heavy snow most pixels of a coarse image hold one, and ``closest`` shows the snow
            instead of the street behind it.
        support_m, support_frac: the range tolerance (metres, fraction of the range).
        support_spacing: the neighbour test's multiple of the median spacing; 0 turns it off
            (then only rays of the same pixel support a return).
    """

    rows: int = 64
    cols: int = 360
    fov_up_deg: float = 3.0
    fov_down_deg: float = -25.0
    max_range: float = 80.0
    min_range: float = 1.0
    pixel_return: str = "closest"
    support_m: float = 0.3
    support_frac: float = 0.05
    support_spacing: float = 3.0

    def __post_init__(self) -> None:
        if self.rows < 1 or self.cols < 1:
            raise ConfigError(f"range image size must be positive, got {self.rows}x{self.cols}")
        if not self.fov_up_deg > self.fov_down_deg:
            raise ConfigError(
                f"fov_up_deg ({self.fov_up_deg}) must be above fov_down_deg ({self.fov_down_deg})"
            )
        if not self.max_range > self.min_range >= 0:
            raise ConfigError(f"need max_range > min_range >= 0, got {self.max_range}")
        if self.pixel_return not in PIXEL_RETURNS:
            raise ConfigError(f"pixel_return={self.pixel_return!r}: use one of {PIXEL_RETURNS}")
        if self.support_spacing < 0:
            raise ConfigError(f"support_spacing must be >= 0, got {self.support_spacing}")

    @property
    def shape(self) -> tuple[int, int]:
        return self.rows, self.cols

    def to_dict(self) -> dict[str, float]:
        """The fields; the pixel rule's only when it is not ``closest``, so that cache keys
        and the projections recorded before it existed stay what they were."""
        out = asdict(self)
        if self.pixel_return == "closest":
            for key in ("pixel_return", "support_m", "support_frac", "support_spacing"):
                out.pop(key)
        return out

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_config(
        cls, cfg: Mapping[str, Any] | None, cols: int | None = None, rows: int | None = None
    ) -> RangeProjection:
        """From a sensor config. ``cols``/``rows`` override the image size (e.g. the network's).

        Accepts ``rows|beams|channels``, ``fov_up_deg|elevation_max_deg``,
        ``fov_down_deg|elevation_min_deg``, ``max_range``; an explicit list of beam
        elevations (``elevations_deg``) also works.
        """
        cfg = dict(cfg or {})
        if "projection" in cfg and isinstance(cfg["projection"], Mapping):
            cfg = {**cfg, **cfg["projection"]}
        elev = cfg.get("elevations_deg") or cfg.get("beam_elevations_deg")
        up = _pick(cfg, _UP_KEYS)
        down = _pick(cfg, _DOWN_KEYS)
        n_rows = _pick(cfg, _ROW_KEYS)
        if elev is not None and len(elev) > 0:
            elev = np.asarray(elev, dtype=np.float64)
            up = float(elev.max()) if up is None else up
            down = float(elev.min()) if down is None else down
            n_rows = len(elev) if n_rows is None else n_rows
        if up is None or down is None or n_rows is None:
            raise ConfigError(
                "sensor config needs rows (beams) and vertical field of view "
                f"(fov_up_deg/fov_down_deg or elevations_deg); got keys {sorted(cfg)}"
            )
        up, down = float(up), float(down)
        # Pad the vertical field of view by half a beam so the outer beams land inside.
        half = 0.5 * (up - down) / max(int(n_rows) - 1, 1)
        return cls(
            rows=int(rows if rows is not None else n_rows),
            cols=int(cols if cols is not None else _pick(cfg, ("cols", "columns"), 360)),
            fov_up_deg=up + half,
            fov_down_deg=down - half,
            max_range=float(_pick(cfg, _RANGE_KEYS, 80.0)),
            min_range=float(_pick(cfg, ("min_range", "min_range_m"), 1.0)),
        )

    @classmethod
    def infer(
        cls, points: np.ndarray, cols: int = 360, max_range: float = 80.0, rows: int | None = None
    ) -> RangeProjection:
        """``sensor=auto``: the vertical field of view and beam count from a scan's elevations.

        The field of view spans the 0.5 / 99.5 percentiles of the elevations; beams are counted
        as the peaks of a 0.05 degree elevation histogram (spinning LiDARs: 64 on KITTI's
        HDL-64E); for non-repetitive patterns (no clear rings) the row count falls back to the
        field of view at 0.5 degree per row.
        """
        xyz = np.asarray(points)[:, :3].astype(np.float64)
        r = np.linalg.norm(xyz, axis=1)
        ok = (r > 1.0) & (r < max_range)
        if ok.sum() < 100:
            raise DataError("<scan>", f"sensor=auto needs >= 100 valid returns, got {ok.sum()}")
        el = np.degrees(np.arcsin(xyz[ok, 2] / r[ok]))
        down, up = (float(v) for v in np.percentile(el, [0.5, 99.5]))
        if rows is None:
            from scipy.signal import find_peaks

            bw = 0.05  # degrees per histogram bin
            hist, _ = np.histogram(el, bins=np.arange(down - 0.5, up + 0.5, bw))
            smooth = np.convolve(hist, np.ones(3) / 3, mode="same")
            peaks, _ = find_peaks(
                smooth, distance=int(0.25 / bw), prominence=0.2 * np.median(smooth[smooth > 0])
            )
            # Clear rings (spinning LiDAR): one peak per beam; else (rosette) 0.5 deg per row.
            rows = len(peaks) if 4 <= len(peaks) <= 256 else int(np.ceil((up - down) / 0.5))
        return cls.from_config(
            {"rows": rows, "fov_up_deg": up, "fov_down_deg": down, "max_range": max_range},
            cols=cols,
        )

    # ------------------------------------------------------------------ projection
    def pixel_coords(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Rows, columns (int64) and ranges (float64, metres) of ``(N, 3+)`` points.

        Points outside the range limits get row -1.
        """
        xyz = np.asarray(points)[:, :3].astype(np.float64)
        r = np.linalg.norm(xyz, axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            el = np.degrees(np.arcsin(np.clip(xyz[:, 2] / np.maximum(r, 1e-9), -1, 1)))
        az = np.arctan2(xyz[:, 1], xyz[:, 0])
        v = np.floor((self.fov_up_deg - el) / (self.fov_up_deg - self.fov_down_deg) * self.rows)
        u = np.floor((az + np.pi) / (2 * np.pi) * self.cols).astype(np.int64) % self.cols
        v = v.astype(np.int64)
        bad = (r < self.min_range) | (r > self.max_range) | (v < 0) | (v >= self.rows)
        v[bad] = -1
        return v, u, r

    def fraction_inside(self, points: np.ndarray) -> float:
        """Fraction of in-range returns whose elevation falls inside the image rows."""
        xyz = np.asarray(points)[:, :3].astype(np.float64)
        r = np.linalg.norm(xyz, axis=1)
        ok = (r >= self.min_range) & (r <= self.max_range)
        if not ok.any():
            return 0.0
        v, _, _ = self.pixel_coords(xyz[ok])
        return float((v >= 0).mean())

    def check_fits(self, points: np.ndarray, min_fraction: float = 0.8, name: str = "<scan>"):
        """Raise :class:`DataError` when the projection's field of view does not fit the scan."""
        frac = self.fraction_inside(points)
        if frac < min_fraction:
            raise DataError(
                name,
                f"only {frac:.0%} of the returns fall inside the sensor projection "
                f"(elevation {self.fov_down_deg:.1f}..{self.fov_up_deg:.1f} deg); "
                "choose the right sensor= config or sensor=auto",
            )

    def project(self, points: np.ndarray) -> dict[str, np.ndarray]:
        """Range image of ``(N, 3+)`` points: one return per pixel, by ``pixel_return``.

        Returns ``range`` (float32 (H, W), metres, 0 where empty), ``intensity`` (float32,
        0 where empty, column 3 of the scan or 0), ``index`` (int64, -1 where empty).
        """
        v, u, r = self.pixel_coords(points)
        keep = np.flatnonzero(v >= 0)
        if self.pixel_return == "closest":
            order = keep[np.argsort(-r[keep], kind="stable")]  # far first, near overwrites
            index = np.full(self.rows * self.cols, -1, dtype=np.int64)
            index[v[order] * self.cols + u[order]] = order
        else:
            index = self._supported_index(
                np.asarray(points)[:, :3], keep, v[keep] * self.cols + u[keep], r
            )
        index = index.reshape(self.rows, self.cols)
        valid = index >= 0
        rng = np.zeros((self.rows, self.cols), dtype=np.float32)
        rng[valid] = r[index[valid]]
        inten = np.zeros((self.rows, self.cols), dtype=np.float32)
        pts = np.asarray(points)
        if pts.shape[1] > 3:
            inten[valid] = pts[index[valid], 3]
        return {"range": rng, "intensity": inten, "index": index}

    def _supported_index(
        self, xyz: np.ndarray, ids: np.ndarray, pixel: np.ndarray, r: np.ndarray
    ) -> np.ndarray:
        """Per flat pixel the point of ``ids`` (in pixels ``pixel``; ``xyz`` and ranges ``r``
        index all points) that ``pixel_return=supported`` shows, -1 where empty."""
        order = np.lexsort((r[ids], pixel))  # by pixel, then near to far
        ids, pixel = ids[order], pixel[order]
        rr = r[ids]
        same = pixel[1:] == pixel[:-1]
        close = same & (np.diff(rr) <= self.support_m + self.support_frac * rr[1:])
        supported = np.r_[False, close] | np.r_[close, False]
        starts = np.r_[True, ~same]
        if self.support_spacing > 0 and len(ids) > 1:
            # only returns in front of their pixel's first range-supported one can change it
            group = np.cumsum(starts) - 1
            first_sup = np.full(group[-1] + 1, len(ids))
            np.minimum.at(first_sup, group[supported], np.flatnonzero(supported))
            ask = (np.arange(len(ids)) < first_sup[group]) & ~(starts & np.r_[~same, True])
            if ask.any():
                supported[ask] = self._has_neighbour(xyz[ids], rr, ask)
        index = np.full(self.rows * self.cols, -1, dtype=np.int64)
        index[pixel[starts]] = ids[starts]  # the nearest return, where no return is supported
        pixels, first = np.unique(pixel[supported], return_index=True)
        index[pixels] = ids[supported][first]
        return index

    def _has_neighbour(self, xyz: np.ndarray, r: np.ndarray, ask: np.ndarray) -> np.ndarray:
        """Whether each return in ``ask`` has a neighbour in ``xyz`` within
        ``support_spacing`` x the median angular neighbour spacing x its range."""
        from scipy.spatial import cKDTree  # noqa: PLC0415 - only the supported rule needs it

        tree = cKDTree(xyz, balanced_tree=False, compact_nodes=False)
        step = max(1, len(xyz) // 4096)  # the median spacing from an even sample of the scan
        dist, _ = tree.query(xyz[::step], k=2)
        spacing = float(np.median(dist[:, 1] / np.maximum(r[::step], 1e-3)))
        dist, _ = tree.query(xyz[ask], k=2)
        return dist[:, 1] <= self.support_spacing * spacing * np.maximum(r[ask], 1e-3)

    def image(self, points: np.ndarray, channels: tuple[str, ...] = ("range", "intensity")):
        """Network input ``float32 (C, H, W)``: normalised range (r / max_range), intensity
        (scaled to 0..1 when it looks like 0..255), validity mask; chosen by ``channels``."""
        proj = self.project(points)
        out = []
        for ch in channels:
            if ch == "range":
                out.append(proj["range"] / self.max_range)
            elif ch == "intensity":
                inten = proj["intensity"]
                if inten.size and inten.max() > 1.5:
                    inten = inten / 255.0
                out.append(inten)
            elif ch == "mask":
                out.append((proj["index"] >= 0).astype(np.float32))
            elif ch == "height":
                z = np.zeros_like(proj["range"])
                valid = proj["index"] >= 0
                z[valid] = np.asarray(points)[proj["index"][valid], 2] / 10.0
                out.append(z)
            else:
                raise ConfigError(
                    f"unknown range-image channel {ch!r} (range|intensity|mask|height)"
                )
        return np.stack(out).astype(np.float32)


def projection_from_sensor(
    sensor: Mapping[str, Any] | str | None,
    points: np.ndarray | None = None,
    cols: int | None = None,
    rows: int | None = None,
) -> RangeProjection:
    """The projection for ``sensor=`` (a config mapping, or ``"auto"`` with a sample scan)."""
    name = sensor if isinstance(sensor, str) else (sensor or {}).get("name")
    if name == "auto" or (isinstance(sensor, Mapping) and sensor.get("auto")):
        if points is None:
            raise ConfigError("sensor=auto needs a sample scan to infer the projection from")
        return RangeProjection.infer(points, cols=cols or 360, rows=rows)
    if isinstance(sensor, str):
        raise ConfigError(f"sensor {sensor!r}: pass the sensor config mapping, or 'auto'")
    return RangeProjection.from_config(sensor, cols=cols, rows=rows)


def gt_projection_for(
    seq,
    sensor: Mapping[str, Any],
    rows: int | None,
    cols: int | None,
    sample_points: np.ndarray | None = None,
) -> RangeProjection:
    """Overlap ground-truth grid of a sequence: its own sensor (simulator ``meta.yaml``) or
    ``sensor``; by default half its beams x half its azimuth samples, so pixels are dense.
    ``sensor=auto`` infers beams and field of view from ``sample_points``."""
    s = sequence_sensor(seq, sensor)
    if s.get("name") == "auto" or s.get("auto"):
        if sample_points is None:
            raise ConfigError("sensor=auto needs a sample scan to infer the projection from")
        inferred = RangeProjection.infer(
            sample_points, cols=360, max_range=_pick(s, _RANGE_KEYS, 80.0)
        )
        s = {"rows": inferred.rows, "fov_up_deg": inferred.fov_up_deg,
             "fov_down_deg": inferred.fov_down_deg, "max_range": inferred.max_range,
             "columns": int(cols * 2) if cols else 1024}  # fmt: skip
    beams = int(s.get("rows") or s.get("beams") or 64)
    columns = int(s.get("columns") or 1800)
    return RangeProjection.from_config(
        s, rows=int(rows or max(beams // 2, 1)), cols=int(cols or max(columns // 2, 90))
    )


#: per-sensor pipeline settings a ``configs/sensor/<name>.yaml`` may set (odometry, loop
#: verification, the horizontal field of view for loop context); a simulator meta.yaml's
#: sensor may lack them
PIPELINE_KEYS = ("odometry", "verification", "fov_h_deg")


def sensor_pipeline_settings(name: str) -> dict:
    """The :data:`PIPELINE_KEYS` entries of ``configs/sensor/<name>.yaml`` (``{}`` when there is
    no such file or it sets none)."""
    import yaml

    from dlc.config_path import config_dir

    path = config_dir() / "sensor" / f"{name}.yaml"
    if not name or not path.is_file():
        return {}
    cfg = yaml.safe_load(path.read_text()) or {}
    return {k: cfg[k] for k in PIPELINE_KEYS if isinstance(cfg.get(k), Mapping)}


def sequence_sensor(seq, sensor: Mapping[str, Any]) -> dict:
    """The sensor config recorded in the sequence's ``meta.yaml`` (simulator), else ``sensor``.
    A recorded sensor takes the per-sensor pipeline settings (:data:`PIPELINE_KEYS`) it does
    not record from its ``configs/sensor/<name>.yaml``."""
    meta = seq.meta or {}
    for key in ("sensor_config", "sensor"):
        s = meta.get(key)
        if isinstance(s, Mapping) and ("rows" in s or "beams" in s):
            return {**sensor_pipeline_settings(str(s.get("name", ""))), **dict(s)}
    return dict(sensor)


def recorded_sensor_name(seq) -> str:
    """Name of the sensor a sequence's ``meta.yaml`` records (simulator), ``""`` when none."""
    return str(sequence_sensor(seq, {}).get("name", ""))
