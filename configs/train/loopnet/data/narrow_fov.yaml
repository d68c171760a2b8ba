# LC-Net for narrow horizontal fields of view (checkpoints/lc_net_narrow.pt): the Livox Avia
# sequences of configs/suite/sensors.yaml only, every keyframe described with 40 m of trailing
# context (context_m=auto, dlc.loop.context), so that opposite-direction revisits of a 70 deg
# forward view share something. Validation: the Livox urban sequence 39 (never a test one).
defaults:
  - synthetic
  - _self_
root: datasets/synthetic_sensors
train_sequences: ["32", "33", "34", "62", "63", "64", "65", "66", "67", "68", "69", "79"]
val_sequences: ["39"]
context_m: auto
forbidden_sequences: ["00", "02", "05", "08", "60", "70", "50", "51", "52"]
