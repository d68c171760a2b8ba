# LC-Net data for noisy scenes: data=sensors (the HDL-64 loop sequences and the five-sensor suite,
# the simulator's default glass / mixed-pixel / outlier noise) pooled with the weather suite
# (configs/suite/weather.yaml: five sensors at 10 Hz with motion distortion, falling snow and
# rain of rates 0.03-0.45, 72-77 heavy snowfall, and low-noise clear sequences), so that the
# network learns keyframes with the weather and ghosts it will meet. Validation adds the
# weather suite's 93 / 94 / 78 and the noisy-scene validation suite (configs/suite/noise_val.yaml,
# 100-104: snow, rain, glass-dense street and corridor); the noisy-scene test suite 110-117
# (scripts/bench_noise.py) is refused like every test sequence.
#   python scripts/make_synthetic.py suite=sensors / suite=weather / suite=noise_val
defaults:
  - sensors
  - _self_
extra_sources:
  - root: datasets/synthetic_sensors
    train_sequences: ["20", "21", "22", "23", "24", "25", "26", "27", "28", "29", "30", "31",
                      "32", "33", "34"]
    val_sequences: ["35", "36", "37", "38", "39"]
  - root: datasets/synthetic_weather
    train_sequences: ["83", "84", "85", "86", "87", "88", "89", "90", "91", "92", "72", "73",
                      "74", "75", "76", "77"]
    val_sequences: ["93", "94", "78"]
  - root: datasets/synthetic_noise_val
    val_sequences: ["100", "101", "102", "103", "104"]
forbidden_sequences: ["00", "02", "05", "08", "60", "70", "50", "51", "52", "110", "111", "112",
                      "113", "114", "115", "116", "117"]
