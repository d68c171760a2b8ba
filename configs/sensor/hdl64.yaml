# Velodyne HDL-64E (KITTI). Shared by the simulator and the range-image / loop-closure code.
name: hdl64
type: spinning          # spinning | rosette
rows: 64                # beams
beams: ${.rows}
fov_up_deg: 2.0
fov_down_deg: -24.8
fov_h_deg: 360.0         # all around (LC-Net adds trailing context below 180 deg)
columns: 320            # azimuth samples per sweep, 1.125 deg (real HDL-64E at 10 Hz: ~2000;
                        # 320 keeps suite=default within ~3 GB). Range images: 64 x 320.
min_range_m: 2.5
max_range_m: 120.0
rate_hz: 10.0
# Intensity: readers divide the raw values by this scale into [0, 1] (dlc.io.intensity). auto
# infers it from the first readable scan (max <= 1: 1, <= 255: 255, else 65535) and logs it; a
# number fixes it (sensor.intensity_scale=255). KITTI's HDL-64E scans store 0-1 reflectance (1);
# the Velodyne ROS driver publishes 0-255 (255). dlc's simulator writes 0-1 for every sensor,
# whatever this says (dataset=synthetic reads it with 1).
intensity_scale: auto
# simulator only
azimuth_jitter: true    # each sweep starts at a random fraction of a column
range_sigma_m: 0.02     # 1-sigma range noise (added to the noise model's foliage extra)
intensity_sigma: 0.02
