"""dlc: D-LC-Nets (Denoise-Net + LC-Net) for LiDAR SLAM in noisy environments."""

from dlc.errors import DataError, DlcError

__all__ = ["DlcError", "DataError"]
__version__ = "0.1.0"
