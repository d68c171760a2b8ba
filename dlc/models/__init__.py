"""Networks. D-Net lives in :mod:`dlc.models.denoise_net`."""

from dlc.models.denoise_net import DenoiseNet, DenoiseNetConfig, point_visibility

__all__ = ["DenoiseNet", "DenoiseNetConfig", "point_visibility"]
