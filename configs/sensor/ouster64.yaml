# Ouster OS1-64 (Gen 2): 64 beams, 45 deg vertical field of view, 1024 x 10 Hz.
name: ouster64
type: spinning
rows: 64
beams: ${.rows}
fov_up_deg: 22.5
fov_down_deg: -22.5
fov_h_deg: 360.0         # all around (LC-Net adds trailing context below 180 deg)
columns: 1024
min_range_m: 0.8
max_range_m: 120.0
rate_hz: 10.0
# Intensity: readers divide the raw values by this scale into [0, 1] (dlc.io.intensity). auto
# infers it from the first readable scan (max <= 1: 1, <= 255: 255, else 65535) and logs it; a
# number fixes it. The Ouster driver publishes 16-bit intensity / reflectivity: set
# sensor.intensity_scale=65535 for a real recording (a dim first scan under 256 would make auto
# pick 255). dlc's simulator writes 0-1 for every sensor, whatever this says (dataset=synthetic
# reads it with 1).
intensity_scale: auto
# simulator only
azimuth_jitter: true
range_sigma_m: 0.03
intensity_sigma: 0.02
# Loop verification thresholds for this sensor (dlc.slam.verification.LoopVerifier.for_sensor),
# from scripts/calibrate_verification.py sensor=ouster64 on its validation sequence 38
# (configs/suite/sensors.yaml): the configured 0.7 / 0.8 accept 22/22 true and 0 false there;
# these accept the same 22 with a wider margin over the best false candidate (fitness 0.757,
# structure 0.689). A sensor's thresholds only ever tighten the defaults.
verification:
  open3d:
    min_fitness: 0.84
    min_structure_fitness: 0.85
