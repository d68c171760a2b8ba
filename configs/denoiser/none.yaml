# No denoising (every finite point kept).
_target_: dlc.denoise.NoDenoiser
