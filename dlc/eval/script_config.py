"""What the evaluation scripts read from their configs: method lists whose entries name options
of a config group (``loops: [lcnet, scancontext]`` -> ``configs/loop/lcnet.yaml`` ...,
composed by Hydra), and sequence names."""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from contextlib import contextmanager

from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from hydra.errors import MissingConfigException
from omegaconf import DictConfig, OmegaConf

from dlc.config_path import config_dir
from dlc.errors import ConfigError

#: a method-list key of a script config -> the config group whose options it names
LIST_KEYS = {"loops": "loop", "denoisers": "denoiser"}


@contextmanager
def _hydra() -> Iterator[GlobalHydra]:
    """The running Hydra (inside a ``@hydra.main``), else one on dlc's configs for the call."""
    if GlobalHydra.instance().is_initialized():
        yield GlobalHydra.instance()
        return
    with initialize_config_dir(str(config_dir()), version_base="1.3"):
        yield GlobalHydra.instance()


def compose_option(group: str, name: str, overrides: Mapping | None = None) -> DictConfig:
    """The node of option ``name`` of config group ``group`` as Hydra composes it, with
    ``overrides`` merged in; not struct, so callers may set its fields.

    Raises:
        ConfigError: the group has no such option (the message lists the options).
    """
    # the option as a group of an empty primary config, the shared configs on the search path:
    # a job whose primary configs are another folder (train.py's configs/train/<task>) finds it
    overrides_ = [f"hydra.searchpath=[file://{config_dir()}]", f"+{group}={name}"]
    with _hydra():
        try:
            node = compose(overrides=overrides_)[group]
        except MissingConfigException as err:
            options = sorted(err.options or [])
            raise ConfigError(f"{group}={name}: no such option; options: {options}") from None
    OmegaConf.set_struct(node, False)
    return OmegaConf.merge(node, overrides or {})


def compose_script(name: str, overrides: list[str]) -> DictConfig:
    """A script's config (``configs/<name>.yaml``) composed with command-line ``overrides``, as
    that script would see it (no Hydra job is started)."""
    with _hydra():
        return compose(name, overrides=[f"hydra.searchpath=[file://{config_dir()}]", *overrides])


def reject_group_lists(argv: list[str]) -> None:
    """Refuse the old ``loop=a,b`` / ``denoiser=a,b`` form of a method list (Hydra would read
    it as a multirun sweep over the config group).

    Raises:
        ConfigError: names the argument and the ``loops=[...]`` form to use instead.
    """
    for arg in argv:
        key, sep, value = arg.lstrip("+").partition("=")
        for list_key, group in LIST_KEYS.items():
            if sep and key == group:
                names = value.strip("[]")
                raise ConfigError(
                    f"{arg}: method lists are {list_key}=[...] here, "
                    f"e.g. {list_key}=[{names}] (options of configs/{group})"
                )


def sequence_name(s: object) -> str:
    """Hydra reads ``00`` as the integer 0: back to KITTI's two digits."""
    return str(s).zfill(2) if str(s).isdigit() else str(s)
