# Denoise-Net: remove points with outlier logit > threshold, move the rest by the displacement.
_target_: dlc.denoise.dnet.DNetDenoiser
checkpoint: ${oc.env:DLC_DNET_CKPT,checkpoints/denoise_net.pt}
threshold: null       # null: the checkpoint's calibrated threshold (max F1 on validation)
move: true
chunk: 1024
precision: fp32       # fp32 | bf16 (bf16 is slower on CPUs without AVX512-BF16/AMX)
seed: 0
backend: auto         # neighbour search at inference: auto (octree when built) | octree | kdtree | null (checkpoint)
threads: null
