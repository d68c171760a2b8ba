# Real KITTI odometry (or SemanticKITTI) in its own layout: ROOT/sequences/XX, ROOT/poses/XX.txt.
_target_: dlc.io.KittiSequence
root: ${oc.env:KITTI_ROOT,datasets/kitti}
sequence: "00"
# the scans' raw intensity scale, divided out to [0, 1] (dlc.io.intensity): the sensor group's
# (auto without one) | auto | 1 | 255 | 65535 | raw (the file's values, no contract)
intensity_scale: ${oc.select:sensor.intensity_scale,auto}
nonfinite: raise        # raise | drop (NaN/inf rows dropped with a counted warning)
allow_empty: false
skip_bad_frames: false  # the SLAM pipeline skips unreadable frames and interpolates their poses
max_bad_frames: 0.05    # skipping: the run fails past this fraction of unreadable frames
