# Noise models of the simulated LiDAR (dlc/sim/noise.py documents each one and its label).
enabled: true
foliage_extra_sigma_m: 0.04      # added to the sensor's range_sigma_m on foliage
glass:
  reflect_normal: 0.10           # P(reflection ghost) at normal incidence ...
  reflect_grazing: 0.75          # ... rising linearly with (1 - |cos incidence|)
  transmit: 0.35                 # else: P(return from behind the glass)
  surface: 0.35                  # else: P(weak echo of the glass itself); rest: no return
  ghost_gain: 0.6                # intensity factor of reflected returns
  transmit_gain: 0.5
mixed:                           # mixed pixels at depth edges
  prob: 0.5
  edge_threshold_m: 0.6           # a depth edge: range jump to the neighbouring ray > 0.6 m
  edge_relative: 0.15             # ... and > 15 % of the range (grazing ground is no edge)
  fraction: [0.15, 0.85]
outlier:                         # spurious returns in front of the true surface
  prob: 0.004
dropout:
  prob: 0.01
  low_intensity: 0.02
  low_intensity_prob: 0.3
# Falling snow / rain (off unless a sequence gives the block; dlc/sim/noise.py, item 4), e.g.
#   weather: {rate: 0.1, range_scale_m: 6.0, max_range_m: 30.0, intensity: [0.0, 0.04]}
# rate: P(particle) per ray that meets a surface; range ~ min_range + Exp(range_scale_m), kept
# in front of the return and within max_range_m; reflectance uniform in `intensity`.
