# Statistical outlier removal (Open3D).
_target_: dlc.denoise.SOR
nb_neighbors: 20
std_ratio: 2.0
