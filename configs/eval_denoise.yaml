# python scripts/eval_denoise.py dataset=synthetic denoisers=[dnet,sor,ror,dror,none]
# Local maps (window scans in the keyframe frame, GT poses) of the test sequences.
defaults:
  - dataset: synthetic
  - _self_

denoisers: [dnet, sor, ror, dror, none]  # options of configs/denoiser, composed by Hydra
dnet_checkpoint: checkpoints/denoise_net.pt
dnet_variants: null        # more D-Net rows: {label: checkpoint}, e.g. the loss ablations
sequences: ["00", "02", "05", "08", "60", "70"]
maps_per_sequence: 3       # keyframes spread evenly over each sequence
keyframe_distance_m: 2.0   # local maps as pipeline=full builds them: the scans since the last
window: null               #   keyframe (null: a fixed `window` of scans ending at each frame)
voxel_m: 0.2               # the pipeline's local-map voxel (configs/pipeline/full.yaml)
mesh: true                 # point-to-mesh distance with sequences/XX/mesh.ply
png: true
threads: 2
progress: true
out_dir: outputs/eval_denoise/${now:%Y-%m-%d}/${now:%H-%M-%S}

hydra:
  run:
    dir: ${out_dir}
  job:
    chdir: false
