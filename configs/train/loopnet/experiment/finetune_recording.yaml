# @package _global_
# LC-Net fine-tuned on a user's own recording with poses (data=recording), from the shipped
# checkpoint for its field of view (init_from=auto: checkpoints/lc_net.pt, or lc_net_narrow.pt
# below 180 deg): a few epochs at a small learning rate. The one command that also scores the
# shipped and fine-tuned networks on the held-back part and chooses the verification thresholds:
#   python scripts/finetune_recording.py dataset=generic dataset.path=SCANS dataset.poses=POSES \
#       dataset.times=TIMES
# Training alone: python train.py loopnet experiment=finetune_recording dataset=generic ...
defaults:
  - /dataset: generic
  - override /data: recording

init_from: auto
out_dir: outputs/finetune_recording/${now:%Y-%m-%d_%H-%M-%S}
trainer:
  epochs: 6
  optimizer: {lr: 1.0e-4}
  scheduler: {gamma: 0.9}
# scripts/finetune_recording.py, after training (dlc.eval.finetune_recording): the held-back part
# scored with the shipped and the fine-tuned LC-Net, the verification thresholds and D-Net's
# operating point chosen on the fine-tuned one's held-back candidates
finetune:
  loop: lcnet             # the configs/loop option scored (shipped: its own checkpoints)
  verification: open3d    # the configs/verification option whose thresholds are chosen
  denoiser: dnet          # the D-Net option (configs/denoiser) whose operating point is chosen | none
  max_false: 0            # false candidates the chosen thresholds may accept
  candidates_per_query: 3 # best LC-Net candidates of each held-back query registered (the
                          # runners-up are the false candidates a revisit-only tail lacks)
  candidate_neighbors: 2  # keyframes each side merged into a candidate's map (the loop closer's)
  local_map_frames: 1     # scans per keyframe cloud (1: the keyframe's scan)
  progress: true
