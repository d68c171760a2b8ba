# A custom spinning LiDAR given by its beam count and elevation limits, e.g.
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
# simulator only
azimuth_jitter: true
range_sigma_m: 0.03
intensity_sigma: 0.02
