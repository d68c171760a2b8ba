# dlc's simulator output (scripts/make_synthetic.py), KITTI layout plus clean/, labels/, imu.txt.
_target_: dlc.io.KittiSequence
root: datasets/synthetic
sequence: "00"
intensity_scale: 1      # dlc's simulator writes 0-1 intensities for every sensor (dlc.io.intensity)
nonfinite: raise
allow_empty: false
skip_bad_frames: false
max_bad_frames: 0.05    # skipping: the run fails past this fraction of unreadable frames
