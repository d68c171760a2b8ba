# python scripts/calibrate_keyframe_denoiser.py [checkpoint=outputs/dn/X/dnet.pt] [output=Y.pt]
# Chooses a D-Net checkpoint's single-scan operating point (operating_points.single_scan): the
# outlier threshold the loop detector's keyframes are cleaned at (eval_loop_closure's
# denoiser_overrides). Its local-map threshold was set for multi-scan maps, where a point's
# neighbourhood is dense; a single scan is sparse beyond 20 m, and at that threshold D-Net
# drops the far structure a place descriptor lives on. Candidates: the map threshold plus each
# of `offsets` (logits); chosen: the one with the best mean LC-Net F1max over the VALIDATION
# sequences below (ties: the smaller offset), then written into the checkpoint.
# (dlc.eval.keyframe_denoiser)
checkpoint: checkpoints/denoise_net_lite.pt
output: null              # null: the checkpoint itself, rewritten with the operating point
denoiser: dnet            # the configs/denoiser option that loads it
name: single_scan         # the operating point's name
offsets: [0.0, 1.0, 2.0, 3.0, 4.0]
root: datasets/synthetic_noise_val      # python scripts/make_synthetic.py suite=noise_val
sequences: ["100", "101", "102", "103", "104", "105"]   # snow, heavy snow, rain, two glass-dense,
                          # VLP-16 heavy snow
loops: [lcnet]            # the detector scored (the first of the list)
lcnet_checkpoint: null    # null: configs/loop/lcnet.yaml's checkpoints/lc_net.pt
loop_eval_overrides: []   # more eval_loop_closure overrides
threads: 2
out_dir: outputs/calibrate_keyframe_denoiser/${now:%Y-%m-%d}/${now:%H-%M-%S}

defaults:
  - _self_
  - override hydra/job_logging: stdout

hydra:
  run:
    dir: .
  output_subdir: null
  job:
    chdir: false
