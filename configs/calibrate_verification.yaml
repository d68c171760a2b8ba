# python scripts/calibrate_verification.py runs=[outputs/calib/19] dataset.root=datasets/synthetic_loop
# python scripts/calibrate_verification.py sensor=vlp16 runs=[outputs/calib/sensors/35] \
#     dataset.root=datasets/synthetic_sensors      (per sensor: prints the configs/sensor block)
# Picks loop-verification thresholds from pipeline=full runs on VALIDATION sequences made with
# permissive verification (verification.min_fitness=0 verification.min_structure_fitness=0
# verification.max_rmse_m=10 verification.sensor_thresholds=false
# pipeline.stages.0.loop_closer.drift_ratio=null): a candidate is true when its keyframes are
# within true_distance_m (ground truth). Never calibrate on a test sequence.
defaults:
  - sensor: null          # sensor=NAME: the runs must be of that sensor (meta.yaml); a choice
  - dataset: synthetic
                          # that only tightens the configured thresholds (losing no true
                          # candidate) is printed as its configs/sensor/NAME.yaml block
  - verification: open3d  # the method the runs used; its thresholds are scored as the default
  - _self_

runs: ???                 # run directories; each run's metrics.json names its sequence
true_distance_m: 4.0
max_translation_m: ${verification.max_translation_m}   # the verifier's distance gate
max_false: 0              # allowed accepted false candidates
out_dir: outputs/calibrate_verification/${now:%Y-%m-%d}/${now:%H-%M-%S}

hydra:
  run:
    dir: ${out_dir}
  job:
    chdir: false
