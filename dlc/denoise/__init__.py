"""Denoisers behind one interface: classical (SOR, ROR, DROR) and D-Net.

``hydra.utils.instantiate(cfg.denoiser)`` builds one from ``configs/denoiser/*.yaml``;
``denoiser(points, origin=None) -> DenoiseResult(points, kept, score, seconds)``.
"""

from dlc.denoise.base import Denoiser, DenoiseResult, NoDenoiser
from dlc.denoise.classical import DROR, ROR, SOR

__all__ = ["DROR", "ROR", "SOR", "DenoiseResult", "Denoiser", "NoDenoiser", "DNetDenoiser"]


def __getattr__(name: str):  # D-Net pulls in torch: import lazily
    if name == "DNetDenoiser":
        from dlc.denoise.dnet import DNetDenoiser

        return DNetDenoiser
    raise AttributeError(name)
