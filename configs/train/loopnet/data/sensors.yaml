# Sensor-agnostic LC-Net data (for recordings of other sensors): the HDL-64 loop sequences of synthetic.yaml pooled
# with the multi-sensor suite (configs/suite/sensors.yaml: vlp16, vlp32c, hdl64, ouster64,
# livox_avia in urban / garden / corridor, each with same- and opposite-direction revisits;
# `python scripts/make_synthetic.py suite=sensors`). Each sequence is projected with its own
# sensor's vertical field of view into the network's grid. Validation: 19 and the per-sensor
# urban sequences 35-39 (also where the per-sensor thresholds are chosen; never a test one).
defaults:
  - synthetic
  - _self_
extra_sources:
  - root: datasets/synthetic_sensors
    train_sequences: ["20", "21", "22", "23", "24", "25", "26", "27", "28", "29", "30", "31",
                      "32", "33", "34"]
    val_sequences: ["35", "36", "37", "38", "39"]
forbidden_sequences: ["00", "02", "05", "08", "60", "70", "50", "51", "52"]
