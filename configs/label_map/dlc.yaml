# dlc's simulator labels (dlc.io.labels, lower 16 bits): every non-clean class is noise to remove,
# the same rule as D-Net's training targets (dlc.io.labels.is_noise).
name: dlc
noise: {1: ghost, 2: outlier, 3: mixed, 4: weather}
