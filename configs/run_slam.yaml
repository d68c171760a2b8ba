# python scripts/run_slam.py dataset=kitti dataset.root=ROOT dataset.sequence=00 \
#     pipeline=odometry out_dir=DIR          (dataset=synthetic / dataset=generic dataset.path=...)
defaults:
  - sensor: hdl64          # the recording's sensor (dataset=generic / rosbag: auto, inferred)
  - dataset: kitti
  - odometry: kiss_icp
  - pipeline: odometry     # odometry (bare KISS-ICP) | full (the groups below)
  - denoiser: none         # pipeline=full: none | sor | ror | dror | dnet
  - loop: none             # pipeline=full: none | scancontext | lcnet | mapclosures
  - verification: open3d   # pipeline=full: open3d | kiss
  - backend: isam2         # pipeline=full: isam2 | posegraph
  - _self_

out_dir: outputs/${now:%Y-%m-%d}/${now:%H-%M-%S}
overwrite: false         # true: remove an earlier run's files in out_dir first (else it is refused)
# Sensor-specific scan correction, applied to the input of every method alike:
#   auto: kitti_hdl64 for dataset=kitti sensor=hdl64 recordings (not the simulator's), else none
#   kitti_hdl64: KISS-ICP's vertical-angle fix of KITTI's HDL-64E calibration; none: off
scan_correction: auto
progress: true
plots: true

hydra:
  run:
    dir: ${out_dir}
  job:
    chdir: false
