# Dynamic radius outlier removal (Charron et al. 2018): r = max(r_min, beta * range * alpha).
_target_: dlc.denoise.DROR
alpha_deg: 1.125      # horizontal resolution: synthetic hdl64 = 360/320 deg; real HDL-64E ~0.17
beta: 3.0
r_min: 0.04
min_neighbors: 3
backend: kdtree
