# Pairs mined from the synthetic suite (scripts/make_synthetic.py), dlc.data.loop_pairs.
root: datasets/synthetic
train_sequences: ["10", "11", "12", "13", "14", "15", "16", "17", "18"]
val_sequences: ["19"]                 # also the evaluation's threshold-selection sequence
forbidden_sequences: ["00", "02", "05", "08", "60", "70"]   # test: refused in training
cache_dir: datasets/cache/loop        # keyframe banks (inputs + mined pairs), .npz
min_distance: 2.0                     # keyframe spacing, metres
search_radius: 15.0                   # pairs are mined within this distance, metres
pairs_per_query: 12                   # revisits (> revisit_gap_s apart) first
revisit_gap_s: 30.0
max_keyframes: null
gt_cols: 900                          # overlap ground-truth range image: sensor rows x 900
pos_threshold: 0.3                    # OverlapNet: positive above 0.3
neg_threshold: 0.15                   # hard negatives: mined pairs below this
pos_fraction: 0.5
hard_fraction: 0.25                   # the rest: random far-apart / cross-sequence negatives
epoch_size: 2048
val_size: 512
