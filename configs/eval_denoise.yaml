# python scripts/eval_denoise.py dataset=synthetic denoisers=[dnet,dnet_full,sor,ror,dror,none]
# python scripts/eval_denoise.py dataset=kitti dataset.root=ROOT sequences=[08] label_map=...
# python scripts/eval_denoise.py dataset=generic dataset.path=FOLDER label_map=wads
#   (a folder of scans, each with its SemanticKITTI .label beside it: scan.bin + scan.label)
# Labelled local maps: keyframe maps along the ground-truth poses, or every scan alone when the
# dataset has no poses. Labels alone give precision / recall / F1 and the real points kept;
# Chamfer and point-to-mesh appear only where clean/ and mesh.ply exist (n/a otherwise).
defaults:
  - sensor: null           # sensor=NAME: the intensity scale (dataset=generic / rosbag: auto)
  - dataset: synthetic
  - label_map: dlc         # which label classes are noise: dlc (simulator) | wads (110 snow)
  - _self_

denoisers: [dnet, dnet_full, sor, ror, dror, none]  # options of configs/denoiser (Hydra):
                           #   dnet the real-time D-Net, dnet_full the paper-size one
dnet_checkpoint: null      # another checkpoint for the dnet row (null: configs/denoiser/dnet.yaml's)
dnet_variants: null        # more D-Net rows: {label: checkpoint}, e.g. the loss ablations
dnet_operating_points: [synthetic_pipeline]  # each D-Net row again as <row>@<point> at these of
                           #   its checkpoint's operating points (thresholds chosen on one training
                           #   source's validation maps; synthetic_pipeline: the simulator's default
                           #   noise on a 10 Hz HDL-64, the conditions of the synthetic test suite)
sequences: ["00", "02", "05", "08", "60", "70"]   # KITTI-layout datasets; a folder is one sequence
maps_per_sequence: 3       # keyframes spread evenly over each sequence (null: all); a sequence
                           #   with fewer uses all it has and says so
keyframe_distance_m: 2.0   # local maps as pipeline=full builds them: the scans since the last
window: null               #   keyframe (null: a fixed `window` of scans ending at each frame)
voxel_m: 0.2               # the pipeline's local-map voxel (configs/pipeline/full.yaml)
intensity_scale: auto      # raw scale of the scans' intensities (dlc.io.intensity): auto | 1 |
                           #   255 | 65535, divided out here to [0, 1]; raw: as the files hold them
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
