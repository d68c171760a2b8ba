"""Config plumbing for the simulator: load options of the configs tree
(:func:`dlc.config_path.config_dir`) by name and merge a suite entry over the base
(``make_synthetic.yaml``) config."""

from __future__ import annotations

import copy
import hashlib
import json
from pathlib import Path

from omegaconf import DictConfig, ListConfig, OmegaConf

from dlc.config_path import config_dir
from dlc.errors import ConfigError


def to_dict(cfg) -> dict:
    """Plain (resolved) Python containers from a DictConfig / dict."""
    if isinstance(cfg, DictConfig | ListConfig):
        return OmegaConf.to_container(cfg, resolve=True)
    return copy.deepcopy(cfg) if cfg is not None else {}


def load_option(group: str, name: str) -> dict:
    """``configs/<group>/<name>.yaml`` as a resolved dict."""
    path = config_dir() / group / f"{name}.yaml"
    if not path.is_file():
        options = sorted(p.stem for p in path.parent.glob("*.yaml"))
        raise ConfigError(f"{group}={name}: no {path}; options: {', '.join(options)}")
    return to_dict(OmegaConf.load(path))


def suite_for_root(root: str | Path) -> str | None:
    """The name of the ``configs/suite`` option whose ``root`` is ``root`` (compared as
    resolved paths from the working directory); None when no suite writes there."""
    want = Path(root).resolve()
    for path in sorted((config_dir() / "suite").glob("*.yaml")):
        suite_root = OmegaConf.load(path).get("root")
        if suite_root and Path(str(suite_root)).resolve() == want:
            return path.stem
    return None


def deep_merge(base: dict, over: dict | None) -> dict:
    """Recursive dict merge (``over`` wins; lists are replaced)."""
    out = copy.deepcopy(base)
    for key, value in (over or {}).items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = deep_merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def sequence_config(base: dict, entry: dict) -> dict:
    """Config of one suite sequence: ``entry`` names ``scene``/``sensor`` options (strings) and may
    override any key (``scene_overrides``, ``sensor_overrides``, ``noise``, ``frames``, ...)."""
    cfg = copy.deepcopy(base)
    cfg.pop("suite", None)
    entry = dict(entry)
    for group in ("scene", "sensor"):
        name = entry.pop(group, None)
        if name is not None:
            cfg[group] = load_option(group, str(name))
        cfg[group] = deep_merge(cfg[group], entry.pop(f"{group}_overrides", None))
    return deep_merge(cfg, entry)


#: keys of a sensor config for reading real recordings of that sensor (the intensity scale,
#: odometry defaults): they change nothing the simulator writes, so no fingerprint holds them
NOT_SIMULATED = ("intensity_scale", "odometry")


def fingerprint(cfg: dict) -> str:
    """Stable hash of everything that determines a sequence's files."""
    keys = ("scene", "sensor", "noise", "frames", "seed", "route", "motion_distortion", "imu",
            "gps")  # fmt: skip
    parts = {k: cfg.get(k) for k in keys}
    if isinstance(parts["sensor"], dict):
        parts["sensor"] = {k: v for k, v in parts["sensor"].items() if k not in NOT_SIMULATED}
    text = json.dumps(parts, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def base_config(**overrides) -> dict:
    """The ``make_synthetic.yaml`` config without Hydra: its defaults list resolved by name
    (``scene``, ``sensor``, ``noise``), then ``overrides`` (``scene="garden"`` selects an option,
    a dict merges into it, other keys replace top-level values)."""
    raw = OmegaConf.to_container(OmegaConf.load(config_dir() / "make_synthetic.yaml"))
    cfg = {}
    for item in raw.pop("defaults", []):
        if isinstance(item, dict):
            for group, option in item.items():
                if option is not None and group in ("scene", "sensor", "noise"):
                    cfg[group] = load_option(group, option)
    for key in ("hydra", "out_dir", "root"):  # where the script writes, not what it generates
        raw.pop(key, None)
    cfg.update(raw)
    for key, value in overrides.items():
        if key in ("scene", "sensor", "noise") and isinstance(value, str):
            cfg[key] = load_option(key, value)
        elif key in ("scene", "sensor", "noise") and isinstance(value, dict):
            cfg[key] = deep_merge(cfg[key], value)
        else:
            cfg[key] = value
    return cfg
