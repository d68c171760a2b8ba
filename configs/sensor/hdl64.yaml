# Velodyne HDL-64E (KITTI). Shared by the simulator and the range-image / loop-closure code.
name: hdl64
type: spinning          # spinning | rosette
rows: 64                # beams
beams: ${.rows}
fov_up_deg: 2.0
fov_down_deg: -24.8
columns: 320            # azimuth samples per sweep, 1.125 deg (real HDL-64E at 10 Hz: ~2000;
                        # 320 keeps suite=default within ~3 GB). Range images: 64 x 320.
min_range_m: 2.5
max_range_m: 120.0
rate_hz: 10.0
# simulator only
azimuth_jitter: true    # each sweep starts at a random fraction of a column
range_sigma_m: 0.02     # 1-sigma range noise (added to the noise model's foliage extra)
intensity_sigma: 0.02
