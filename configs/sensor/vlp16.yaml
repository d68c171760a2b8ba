# Velodyne VLP-16 (Puck). Shared by the simulator and the range-image / loop-closure code.
name: vlp16
type: spinning
rows: 16
beams: ${.rows}
fov_up_deg: 15.0
fov_down_deg: -15.0
columns: 1800           # 0.2 deg at 10 Hz
min_range_m: 1.0
max_range_m: 100.0
rate_hz: 10.0
# simulator only
azimuth_jitter: true
range_sigma_m: 0.03
intensity_sigma: 0.02
