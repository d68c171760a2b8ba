"""Simulator throughput: frames/s per sensor, and full generation / bare ray casting.

    python scripts/bench_sim.py [frames=20] [sensors=[hdl64,vlp16,livox_avia]] [threads=2]

Per sensor, on the same world, trajectory and frames, in one run:
- *bare*: the primary rays only (ray directions + poses, one Embree cast, clean points);
- *full*: everything ``make_synthetic`` does per frame - primary and secondary (glass) casts,
  all noise models, labels, and writing velodyne/labels/clean/timestamps files.
The ratio full / bare is the overhead of the noise models and the writer.
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

import numpy as np
from omegaconf import DictConfig, OmegaConf
from rich.console import Console
from rich.table import Table

from dlc.cli import script_main
from dlc.io.kitti import write_labels, write_point_timestamps, write_scan
from dlc.sim import build_world, load_option
from dlc.sim import noise as nz
from dlc.sim.raycast import RayCaster
from dlc.sim.scan import simulate_scan
from dlc.sim.sensors import Sensor
from dlc.sim.trajectory import make_trajectory


def bench_sensor(world, sensor: Sensor, noise: dict, frames: int, seed: int, threads: int,
                 out: Path) -> dict:  # fmt: skip
    """Time bare casting and full generation of ``frames`` frames (2 warm-up frames first)."""
    traj = make_trajectory(world.grid, world.drive, (frames + 3) / sensor.rate_hz, seed)
    caster = RayCaster(world.mesh, nthreads=threads)
    times = np.arange(frames + 2) / sensor.rate_hz
    result = {}
    for mode in ("bare", "full"):
        points = 0
        t0 = 0.0
        for k, t in enumerate(times):
            if k == 2:
                t0 = time.perf_counter()
            rng = np.random.default_rng([seed, 7, k])
            scan = simulate_scan(caster, traj, sensor, noise, float(t), rng, bare=mode == "bare")
            if mode == "full":
                stem = f"{k:06d}"
                write_scan(out / f"{stem}.bin", scan.points)
                write_labels(out / f"{stem}.label", scan.labels)
                write_scan(out / f"{stem}_clean.bin", scan.clean)
                write_point_timestamps(out / f"{stem}_ts.bin", scan.timestamps)
            if k >= 2:
                points += len(scan.points)
        result[mode] = (time.perf_counter() - t0) / frames
        result[f"{mode}_points"] = points / frames
    result["rays"] = sensor.num_rays
    return result


def main(cfg: DictConfig) -> None:
    """Bare casting vs full generation for every sensor of ``cfg.sensors``; print the table."""
    os.environ.setdefault("OMP_NUM_THREADS", str(cfg.threads))
    scene = OmegaConf.to_container(cfg.scene, resolve=True)
    world = build_world({"scene": scene, "seed": cfg.seed})
    noise = nz.merge_defaults(OmegaConf.to_container(cfg.noise, resolve=True))
    table = Table(title=f"dlc.sim throughput ({world.name}, {world.mesh.num_triangles} triangles, "
                  f"{cfg.threads} threads, {cfg.frames} frames per sensor)")  # fmt: skip
    for col in ("sensor", "rays/frame", "points/frame", "bare cast (ms/frame)",
                "full (ms/frame)", "full (frames/s)", "full / bare"):  # fmt: skip
        table.add_column(col, justify="right")
    with tempfile.TemporaryDirectory() as tmp:
        for name in cfg.sensors:
            sensor = Sensor(load_option("sensor", name))
            r = bench_sensor(world, sensor, noise, int(cfg.frames), int(cfg.seed),
                             int(cfg.threads), Path(tmp))  # fmt: skip
            table.add_row(name, str(r["rays"]), f"{r['full_points']:.0f}",
                          f"{1e3 * r['bare']:.1f}", f"{1e3 * r['full']:.1f}",
                          f"{1 / r['full']:.1f}", f"{r['full'] / r['bare']:.2f}")  # fmt: skip
    Console(width=160).print(table)


if __name__ == "__main__":
    script_main("bench_sim", main)
