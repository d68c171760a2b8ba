# LC-Net with the point-convolution encoder (after the paper's FG-Conv) on the downsampled
# keyframe cloud; same pair head and losses as encoder=range.
_target_: dlc.models.lc_net.LCNetConfig
encoder: point
rows: 16
cols: 180
channels: [range, height, intensity, mask]
widths: [32, 64, 64]      # stem width, then one point convolution per entry after the first
width_downsample: 1
num_points: 1024
point_columns: 90         # azimuth columns = yaw bins of 4 deg
knn: 12
descriptor_dim: 128
max_range: 80.0
