"""Pipelines from composed Hydra configs: the harness (``run_slam``) and the baselines.

``pipeline=odometry`` is bare KISS-ICP through the harness; ``pipeline=full`` adds the
keyframe stage (:class:`dlc.slam.keyframe_slam.KeyframeSlam`). Stages are listed, in order,
under ``pipeline.stages`` (each a ``_target_``, built with ``hydra.utils.instantiate``).
"""

from __future__ import annotations

from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf, open_dict

from dlc.io.frame import Sequence
from dlc.keyframes import KeyframeBuilder
from dlc.loop.range_image import recorded_sensor_name, sequence_sensor
from dlc.slam.baselines import kiss_settings
from dlc.slam.odometry import resolve_deskew, resolve_scan_correction
from dlc.slam.odometry_range import resolve_max_range
from dlc.slam.run_loop import Pipeline


def with_recorded_sensor(cfg: DictConfig, sequence: Sequence | None) -> DictConfig:
    """``cfg`` with its ``sensor`` replaced by the one a simulator sequence records in its
    ``meta.yaml`` (with that sensor config's pipeline settings, e.g. Livox Avia's 60 m odometry
    range), as the loop closer already uses it; ``cfg`` itself for recordings that name none."""
    if sequence is None or not recorded_sensor_name(sequence):
        return cfg
    sensor = OmegaConf.to_container(cfg.sensor, resolve=True) if cfg.get("sensor") else {}
    cfg = cfg.copy()
    with open_dict(cfg):
        cfg.sensor = sequence_sensor(sequence, sensor)
    return cfg


def build_pipeline(
    cfg: DictConfig, sequence: Sequence, dataset_choice: str | None = None
) -> Pipeline:
    """The harness :class:`Pipeline` of a ``run_slam`` config (groups odometry, pipeline):
    ``odometry.deskew: auto``, ``odometry.max_range_m: auto`` (:mod:`dlc.slam.odometry_range`)
    and ``scan_correction: auto`` resolved for ``sequence`` (and
    the ``sensor`` group, or the sensor a simulator sequence records:
    :func:`with_recorded_sensor`)."""
    cfg = with_recorded_sensor(cfg, sequence)
    correction = resolve_scan_correction(
        cfg.scan_correction, dataset_choice, sequence, OmegaConf.select(cfg, "sensor.name")
    )
    odometry = instantiate(
        cfg.odometry,
        deskew=resolve_deskew(cfg.odometry.deskew, sequence),
        max_range_m=resolve_max_range(cfg.odometry.max_range_m, sequence),
        scan_correction=correction,
    )
    keyframes = KeyframeBuilder(**cfg.pipeline.keyframes)
    stages = [instantiate(stage) for stage in cfg.pipeline.stages]
    return Pipeline(odometry, keyframes, stages, correction, name=cfg.pipeline.name)


def build_baseline(
    cfg: DictConfig, sequence: Sequence, dataset_choice: str | None = None
) -> Pipeline:
    """The baseline :class:`Pipeline` of a ``run_baseline`` config: the ``method`` front end
    (a ``_partial_`` node called with the :func:`kiss_settings` of ``odometry``), no
    keyframes, no stages; the sensor as in :func:`build_pipeline`."""
    cfg = with_recorded_sensor(cfg, sequence)
    settings = kiss_settings(OmegaConf.to_container(cfg.odometry, resolve=True), sequence)
    front_end = instantiate(cfg.method)(settings)
    correction = resolve_scan_correction(
        cfg.scan_correction, dataset_choice, sequence, OmegaConf.select(cfg, "sensor.name")
    )
    return Pipeline(front_end, None, [], correction, name=front_end.name)
