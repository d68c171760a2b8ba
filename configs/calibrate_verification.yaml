# python scripts/calibrate_verification.py runs=[outputs/calib/19] dataset.root=datasets/synthetic_loop
# Picks loop-verification thresholds from pipeline=full runs on VALIDATION sequences made with
# permissive verification (verification.min_fitness=0 verification.min_structure_fitness=0
# verification.max_rmse_m=10 pipeline.stages.0.loop_closer.drift_ratio=null): a candidate is
# true when its keyframes are within true_distance_m (ground truth). Never calibrate on a test
# sequence.
defaults:
  - dataset: synthetic
  - _self_

runs: ???                 # run directories; each run's metrics.json names its sequence
true_distance_m: 4.0
max_false: 0              # allowed accepted false candidates
out_dir: outputs/calibrate_verification/${now:%Y-%m-%d}/${now:%H-%M-%S}

hydra:
  run:
    dir: ${out_dir}
  job:
    chdir: false
