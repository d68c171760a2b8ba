# A custom spinning LiDAR given by its beam count and elevation limits (its horizontal field of
# view is measured on the first keyframe for loop detection unless sensor.fov_h_deg is set), e.g.
#   sensor=custom sensor.rows=32 sensor.fov_up_deg=10.67 sensor.fov_down_deg=-30.67   (HDL-32E)
name: custom
type: spinning
rows: 32
beams: ${.rows}
fov_up_deg: 10.0
fov_down_deg: -30.0
columns: 1024
min_range_m: 1.0
max_range_m: 100.0
rate_hz: 10.0
# Intensity: readers divide the raw values by this scale into [0, 1] (dlc.io.intensity). auto
# infers it from the first readable scan (max <= 1: 1, <= 255: 255, else 65535) and logs it; a
# number fixes it: most Velodyne, Hesai and Livox drivers publish 0-255, Ouster 16-bit (65535).
intensity_scale: auto
# Odometry: KISS-ICP's range from the recording's own ranges, as for sensor=auto
# (dlc.slam.odometry_range); a number fixes it.
odometry:
  max_range_m: auto
# simulator only
azimuth_jitter: true
range_sigma_m: 0.03
intensity_sigma: 0.02
