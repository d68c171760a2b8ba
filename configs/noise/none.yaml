# No noise at all: velodyne/ == clean/ (labels all 0). Useful as an upper bound.
enabled: false
