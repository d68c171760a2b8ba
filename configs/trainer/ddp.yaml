# Same as default; launch with `torchrun --nproc_per_node=N train.py <task> trainer=ddp`.
# Each process gets batch_size samples (global batch = N x batch_size); gloo on CPU, NCCL on GPU.
defaults:
  - default
  - _self_
num_workers: 2
