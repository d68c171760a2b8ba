# Pairs mined from a user's own recording with poses (dlc.train.loopnet_task.RecordingLoopData):
# the recording is the `dataset` node (dataset=generic: a folder of scans, dataset=rosbag: a bag;
# dataset.poses= world_T_lidar, e.g. another SLAM system's trajectory). One bank of its keyframes,
# split by time: the last val_fraction of the keyframes are held back (they validate), earlier
# keyframes within holdout_m of a held-back one are left out of training (the held-back revisits'
# partners: no held-back place is learnt), the rest train. Refused with fewer than min_keyframes
# training keyframes, or fewer revisits on a side of the split than its min_*_revisits.
# Used by experiment=finetune_recording (scripts/finetune_recording.py).
_target_: dlc.train.loopnet_task.RecordingLoopData
dataset: ${dataset}
val_fraction: 0.3                 # the held-back tail, a fraction of the keyframes (in time)
holdout_m: 8.0                    # earlier keyframes this close to a held-back one: not trained on
                                  # (= neg_min_distance: farther pairs are negatives anyway)
min_keyframes: 20                 # training keyframes needed
min_train_revisits: 3             # revisit queries needed among the training keyframes (0: learn
                                  # from same-pass pairs alone, e.g. a path that returns only once)
min_held_back_revisits: 3         # and among the held-back queries (what the evaluation scores)
min_travelled_m: 8.0              # a revisit is this far back along the trajectory (the detectors')
init_checkpoints:                 # init_from=auto: the shipped LC-Net for the recording's field of
  wide: checkpoints/lc_net.pt     # view (horizontal >= 180 deg)
  narrow: checkpoints/lc_net_narrow.pt   # (< 180 deg, dlc.loop.context.is_narrow_fov)
cache_dir: datasets/cache/loop    # keyframe banks (inputs + mined pairs), keyed by path and poses
# mining and labelling, as data=synthetic (dlc.data.loop_pairs.build_bank); metres, seconds
min_distance: 2.0                 # keyframe spacing
search_radius: 15.0
pairs_per_query: 10
near_radius: 6.0
far_per_query: 4
revisit_gap_s: 30.0               # also the loop definition of the held-back evaluation
max_keyframes: null
gt_rows: null
gt_cols: null
pos_threshold: 0.3
pos_max_distance: 4.0             # the loop radius: positives and revisits are within it
neg_threshold: 0.15
neg_min_distance: 8.0
pos_fraction: 0.5
hard_fraction: 0.25
epoch_size: 1024
val_size: 256
context_m: auto                   # 40 m of trailing keyframes for a narrow field of view, as
                                  # lc_net_narrow.pt was trained; none for 360 deg sensors
