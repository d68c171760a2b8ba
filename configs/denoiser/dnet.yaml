# Denoise-Net, real-time variant (model=dnet_lite distilled from the paper-size D-Net, fast enough for every keyframe):
# remove points with outlier logit > threshold, move the rest by the displacement.
# The paper-size network: denoiser=dnet_full.
_target_: dlc.denoise.dnet.DNetDenoiser
checkpoint: ${oc.env:DLC_DNET_CKPT,checkpoints/denoise_net_lite.pt}
threshold: null       # null: the checkpoint's calibrated threshold (chosen on all its validation maps)
operating_point: null # or one of the checkpoint's operating_points: the threshold chosen on one
                      # training source's validation maps (synthetic_pipeline: the simulator's
                      # default noise on a 10 Hz HDL-64, the test suite's conditions)
move: true
chunk: 16384          # query points per network call
runtime: auto         # auto: ONNX Runtime on a CPU in fp32, eager torch on a GPU or in bf16 | torch | onnxruntime
precision: fp32       # fp32 | bf16 | auto (bf16 where the CPU has AVX512-BF16/AMX or the GPU bf16)
device: auto          # auto: a GPU when torch sees one | cpu | cuda
seed: 0
backend: auto         # neighbour search at inference: auto (octree when built) | octree | kdtree | null (checkpoint)
threads: null
voxel_m: checkpoint   # the density the network sees: clouds denser than its training voxel (raw
                      # scans) are decided per voxel; null: as given (dlc.denoise.dnet.DNetDenoiser)
