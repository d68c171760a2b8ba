"""Torch datasets and augmentation (denoising patches here; loop pairs in dlc.data.loop*)."""
