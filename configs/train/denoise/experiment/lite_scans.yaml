# @package _global_
# The real-time D-Net fine-tuned for single scans and dark glass reflections (checkpoints/
# README.md, denoise_net_lite.pt): experiment=lite's student, data and teacher, started from
# the shipped checkpoints/denoise_net_lite.pt, with
# - every 2nd training keyframe map also given as its keyframe's scan alone
#   (data.single_scan_every): the loop detector's denoiser cleans single keyframe scans, and a
#   recording of thinned keyframe exports is as sparse, but the maps-only student kept 57 % of
#   a snowy scan's real points beyond 20 m against DROR's 79-88 %. The teacher, trained on
#   maps only, gives no soft targets on them: the labels alone teach there;
# - reflection ghosts darkened by a gain of 0.05-1 in half of the views (data.patch.
#   intensity_augment.ghost_prob / ghost_gain): real reflections are about a twelfth as
#   bright as the real surfaces beside them (../shared/data/README.md), the simulator's about
#   half.
# 40 epochs at Adam 3e-4, x0.3 every 16.
#   python train.py denoise experiment=lite_scans out_dir=outputs/dn/lite_scans
defaults:
  - lite

init_from: checkpoints/denoise_net_lite.pt
trainer:
  epochs: 40
  optimizer: {lr: 3.0e-4}
  scheduler: {step_size: 16, gamma: 0.3}
data:
  single_scan_every: 2
  patch:
    intensity_augment: {ghost_prob: 0.5, ghost_gain: [0.05, 1.0]}
