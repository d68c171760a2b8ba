# python scripts/bench_denoise.py [checkpoint=checkpoints/denoise_net.pt] [points=20000] [bf16=true]
# D-Net inference vs SOR/ROR/DROR on one local map, FLOP efficiency against this machine's peak.
checkpoint: checkpoints/denoise_net.pt   # missing: a randomly initialised D-Net
points: 20000            # points of the benchmark cloud
threads: 2               # torch threads (and OMP_NUM_THREADS unless set)
chunk: 1024              # query points per D-Net forward chunk
reps: 3                  # timed repetitions (best kept)
bf16: false              # also time bf16 autocast
json: null               # write the figures to this file
root: datasets/synthetic # a keyframe map of sequence 00/10/19 here; else a generated street

defaults:
  - _self_
  - override hydra/job_logging: stdout   # no .log file in the working directory

hydra:
  run:
    dir: .
  output_subdir: null
  job:
    chdir: false
