# python scripts/bench_sensors.py [lcnet_checkpoint=PATH] [slam=false]
# The per-sensor loop-closure checks (dlc.eval.sensor_checks) on the test
# sequences of configs/suite/sensors_test.yaml (never trained or calibrated on): thresholds
# come from each sensor's validation sequence (eval_loop_closure's sensor_val_sequences).
root: datasets/synthetic_sensors_test
sequences: ["50", "51", "52"]     # vlp16, ouster64, livox_avia
loops: [lcnet, scancontext]
lcnet_checkpoint: null            # null: configs/loop/lcnet.yaml's checkpoints/lc_net.pt (its
                                  # narrow_fov_checkpoint serves livox_avia either way: try another
                                  # with loop_eval_overrides=[+loop_overrides.lcnet.narrow_fov_checkpoint=P]
                                  # slam_overrides=[denoiser=dnet,loop=lcnet,loop.narrow_fov_checkpoint=P])
loop_eval_overrides: []           # more eval_loop_closure overrides
slam: true                        # also run pipeline=full on each and count far loops
slam_overrides: [denoiser=dnet, loop=lcnet]
targets:
  min_f1max: 0.6                  # LC-Net F1max on each sensor, opposite-direction revisits in
  min_f1_ratio: 0.8               # F1 at the operating threshold >= this x F1max
  max_loop_distance_m: 4.0        # no accepted pipeline loop joins keyframes farther apart
threads: 2
out_dir: outputs/bench_sensors/${now:%Y-%m-%d}/${now:%H-%M-%S}

defaults:
  - _self_
  - override hydra/job_logging: stdout

hydra:
  run:
    dir: .
  output_subdir: null
  job:
    chdir: false
