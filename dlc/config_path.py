"""Where dlc's Hydra configs live: the one place that knows the ``configs/`` folder."""

from __future__ import annotations

from pathlib import Path

from dlc.errors import ConfigError

_PACKAGE = Path(__file__).resolve().parent


def config_dir() -> Path:
    """The ``configs/`` folder: the one shipped inside the package (``dlc/configs``) when it
    exists, else the checkout's (``<repo>/configs``, beside ``pyproject.toml``).

    Raises:
        ConfigError: neither exists (an installed package without its configs).
    """
    packaged = _PACKAGE / "configs"
    if packaged.is_dir():
        return packaged
    checkout = _PACKAGE.parent
    if (checkout / "pyproject.toml").is_file() and (checkout / "configs").is_dir():
        return checkout / "configs"
    raise ConfigError(
        f"no dlc configs folder: looked for {packaged} and {checkout / 'configs'} "
        "(run from a checkout, or install a package that ships dlc/configs)"
    )
