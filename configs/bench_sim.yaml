# python scripts/bench_sim.py [frames=20 sensors=[hdl64,vlp16,livox_avia] threads=2]
defaults:
  - scene: urban
  - noise: default
  - _self_

sensors: [hdl64, vlp16, livox_avia]
frames: 20                # timed frames per sensor (after 2 warm-up frames)
seed: 0
threads: 2                # Embree threads (and OMP_NUM_THREADS)
out_dir: outputs/bench_sim/${now:%Y-%m-%d}/${now:%H-%M-%S}

hydra:
  run:
    dir: ${out_dir}
  job:
    chdir: false
