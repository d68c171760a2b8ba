# python scripts/run_baseline.py method=kiss_slam dataset=kitti dataset.root=ROOT \
#     dataset.sequence=00 out_dir=DIR          (method=kiss_icp: bare KISS-ICP)
defaults:
  - sensor: hdl64        # as in run_slam.yaml: the sensor's scan correction and odometry defaults
  - dataset: kitti
  - method: kiss_slam
  - odometry: kiss_icp   # KISS-ICP settings shared by every method
  - _self_

out_dir: outputs/${now:%Y-%m-%d}/${now:%H-%M-%S}
overwrite: false         # true: remove an earlier run's files in out_dir first (else it is refused)
scan_correction: auto    # as in run_slam.yaml: the same input points for every method
progress: true
plots: true

hydra:
  run:
    dir: ${out_dir}
  job:
    chdir: false
