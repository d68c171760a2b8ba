"""Networks. D-Net lives in :mod:`dlc.models.denoise_net`."""

from dlc.models.denoise_net import DenoiseNet, DenoiseNetConfig

__all__ = ["DenoiseNet", "DenoiseNetConfig"]
