"""Training losses: D-Net (L_Geo, L_R, L_N, outlier BCE)."""

from dlc.losses.denoise import DenoiseLoss, geo_loss, normal_loss, outlier_loss, repulsion_loss

__all__ = ["DenoiseLoss", "geo_loss", "normal_loss", "outlier_loss", "repulsion_loss"]
