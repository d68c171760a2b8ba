# Velodyne VLP-32C (Ultra Puck): 32 beams over +15 .. -25 deg, 200 m, 10 Hz (5-20 Hz).
# Shared by the simulator and the range-image / loop-closure code. The real sensor packs its
# beams densely near the horizon (0.33 deg at best); dlc's simulator spaces them evenly
# (1.29 deg), which keeps the beam count and field of view a range image sees.
name: vlp32c
type: spinning
rows: 32                # beams
beams: ${.rows}
fov_up_deg: 15.0
fov_down_deg: -25.0
fov_h_deg: 360.0         # all around (LC-Net adds trailing context below 180 deg)
columns: 600            # azimuth samples per sweep, 0.6 deg (real VLP-32C at 10 Hz: 1800, 0.2 deg).
                        # 32 x 600 = 19.2 k rays, like hdl64's 64 x 320 (20.5 k): ~0.8 MB per
                        # simulated frame (velodyne + labels + timestamps + clean), so training
                        # suites of several sensors stay a few GB. Range images: 32 x 600.
min_range_m: 1.0
max_range_m: 200.0
rate_hz: 10.0
# Intensity: readers divide the raw values by this scale into [0, 1] (dlc.io.intensity). auto
# infers it from the first readable scan (max <= 1: 1, <= 255: 255, else 65535) and logs it; a
# number fixes it. The Velodyne ROS driver publishes 0-255: a real recording whose first scans
# may all be dark reads right with sensor.intensity_scale=255. dlc's simulator writes 0-1 for
# every sensor, whatever this says (dataset=synthetic reads it with 1).
intensity_scale: auto
# simulator only
azimuth_jitter: true    # each sweep starts at a random fraction of a column
range_sigma_m: 0.03     # 1-sigma range noise (VLP-32C: +-3 cm typical accuracy)
intensity_sigma: 0.02
