# Radius outlier removal (Open3D): >= nb_points (incl. itself) within radius metres.
_target_: dlc.denoise.ROR
nb_points: 4
radius: 0.3
