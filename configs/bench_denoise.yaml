# python scripts/bench_denoise.py ['checkpoints=[checkpoints/denoise_net_lite.pt,outputs/dn/X/best.ckpt]']
# D-Net variants side by side (dlc.eval.denoise_benchmark): points / s, FLOP / point, ms per
# real KITTI keyframe and F1 on labelled synthetic test maps, beside SOR / ROR / DROR; fp32
# matmul peak measured in the same run. Table (results.md / .json) + accuracy_vs_cost.png.
defaults:
  - sensor: null           # sensor=NAME: the intensity scale (dataset=generic / rosbag: auto)
  - dataset: synthetic     # the F1 maps and the 20 k-point timing map (its sequence 00)
  - label_map: dlc
  - _self_
  - override hydra/job_logging: stdout   # no .log file in the working directory

checkpoints:               # D-Net variants side by side (rows dnet[<file stem>])
  - checkpoints/denoise_net.pt
  - checkpoints/denoise_net_lite.pt
modes: [onnxruntime/fp32, torch/fp32, torch/bf16]   # runtime/precision per checkpoint;
                           #   bf16 only where the CPU computes it natively (dlc.device)
points: 20000              # points of the timing cloud
threads: 2                 # torch threads (and OMP_NUM_THREADS unless set)
chunk: 16384               # query points per network call
backend: auto              # neighbour search (configs/denoiser/dnet.yaml)
reps: 3                    # timed repetitions of the network (best kept)
f1:                        # labelled keyframe maps of the synthetic test suite
  sequences: ["00", "02", "05", "08", "60", "70"]
  maps_per_sequence: 1
  keyframe_distance_m: 2.0
  voxel_m: 0.2
real_kitti:                # ms per keyframe on real KITTI local maps (skipped when absent)
  folder: ../shared/data/kitti00_first16
  sequence: "00"
  frames: null
  scan_correction: kitti_hdl64
  scan_voxel_m: 0.2
  intensity_scale: auto
  keyframes: {distance_m: 2.0, rotation_deg: 15.0, voxel_size_m: 0.2}   # pipeline=full's rule
out_dir: outputs/bench_denoise/${now:%Y-%m-%d}/${now:%H-%M-%S}

hydra:
  run:
    dir: .
  output_subdir: null
  job:
    chdir: false
