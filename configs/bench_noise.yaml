# python scripts/bench_noise.py [slam=false] [run=all] [out_dir=DIR]
# The noisy-scene benchmark (dlc.eval.noise_benchmark) on the test sequences of
# configs/suite/noise_test.yaml (never trained, calibrated or chosen on): falling snow / rain at
# several rates and glass-dense scenes. Each sequence's noise (weather rate, glass-dense or not)
# is read from its meta.yaml; a sequence with neither is a clear one.
root: datasets/synthetic_noise_test
sequences: ["110", "111", "112", "113", "114", "115", "116", "117"]
# Detector level: eval_loop_closure with these detectors on raw keyframes and on each denoiser's
# (D-Net at its single-scan operating point: eval_loop_closure's denoiser_overrides, which the
# removal level below builds its denoisers with too)
loops: [lcnet, scancontext]
denoisers: [none, dnet, dror, sor, ror]
lcnet_checkpoint: null            # null: configs/loop/lcnet.yaml's checkpoints/lc_net.pt
val_sequence: none                # F1max and recall@1 need no operating threshold
loop_eval_overrides: []           # more eval_loop_closure overrides (they win), e.g.
                                  # ["denoisers=[none,dnet]"]
# What each denoiser of `denoisers` keeps of the keyframes' real and noise points, by range band
# (dlc.eval.removal_by_range; every `every`-th keyframe); null: skip
removal: {every: 5}
# System level: run_slam pipeline=full loop=lcnet, once per denoiser, into out_dir/slam/<seq>/<d>
slam: true
slam_sequences: null              # null: every sequence; or a subset, e.g. [112,117]
slam_denoisers: [none, dror, sor, ror, dnet]
slam_overrides: [loop=lcnet, odometry.replay=true]   # appended to every run (denoiser=<d>
                                  # comes after them); replay: the runs of a sequence register
                                  # its scans once (the first saves the poses, the others replay)
run: missing                      # missing: reuse finished runs of the same command line,
                                  # checkpoints, configs, code and data (dlc.eval.run_reuse) | all
classical: [dror, sor, ror]       # the classical filters D-Net is compared with
revisit:                          # ground-truth revisits (Table II's: dlc.eval.slam_loops)
  max_distance_m: 4.0
  min_time_gap_s: 30.0
  tolerance_m: 4.0                # an accepted loop between keyframes farther apart is false
targets:
  min_dnet_f1max: 0.85            # LC-Net F1max on D-Net keyframes, every noisy sequence
  max_clear_change: 0.02          # clear sequences: |LC-Net F1max on D-Net - on raw keyframes|
threads: 2
out_dir: outputs/bench_noise/${now:%Y-%m-%d}/${now:%H-%M-%S}

defaults:
  - _self_
  - override hydra/job_logging: stdout

hydra:
  run:
    dir: .
  output_subdir: null
  job:
    chdir: false
