# Real KITTI odometry (or SemanticKITTI) in its own layout: ROOT/sequences/XX, ROOT/poses/XX.txt.
_target_: dlc.io.KittiSequence
root: ${oc.env:KITTI_ROOT,datasets/kitti}
sequence: "00"
nonfinite: raise        # raise | drop (NaN/inf rows dropped with a counted warning)
allow_empty: false
skip_bad_frames: false  # the SLAM pipeline skips unreadable frames and interpolates their poses
max_bad_frames: 0.05    # skipping: the run fails past this fraction of unreadable frames
