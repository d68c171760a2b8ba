# Ouster OS1-64 (Gen 2): 64 beams, 45 deg vertical field of view, 1024 x 10 Hz.
name: ouster64
type: spinning
rows: 64
beams: ${.rows}
fov_up_deg: 22.5
fov_down_deg: -22.5
columns: 1024
min_range_m: 0.8
max_range_m: 120.0
rate_hz: 10.0
# simulator only
azimuth_jitter: true
range_sigma_m: 0.03
intensity_sigma: 0.02
