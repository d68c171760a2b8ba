# dlc's simulator labels (dlc.io.labels, lower 16 bits): every non-clean class is noise to remove.
name: dlc
noise: {1: ghost, 2: outlier, 3: mixed}
