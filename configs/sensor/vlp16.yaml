# Velodyne VLP-16 (Puck). Shared by the simulator and the range-image / loop-closure code.
name: vlp16
type: spinning
rows: 16
beams: ${.rows}
fov_up_deg: 15.0
fov_down_deg: -15.0
fov_h_deg: 360.0         # all around (LC-Net adds trailing context below 180 deg)
columns: 1800           # 0.2 deg at 10 Hz
min_range_m: 1.0
max_range_m: 100.0
rate_hz: 10.0
# Intensity: readers divide the raw values by this scale into [0, 1] (dlc.io.intensity). auto
# infers it from the first readable scan (max <= 1: 1, <= 255: 255, else 65535) and logs it; a
# number fixes it. The Velodyne ROS driver publishes 0-255: a real recording whose first scans
# may all be dark reads right with sensor.intensity_scale=255. dlc's simulator writes 0-1 for
# every sensor, whatever this says (dataset=synthetic reads it with 1).
intensity_scale: auto
# simulator only
azimuth_jitter: true
range_sigma_m: 0.03
intensity_sigma: 0.02
