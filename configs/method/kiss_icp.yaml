# Bare KISS-ICP (kiss_icp.KissICP.register_frame in a plain loop), settings from `odometry`.
name: kiss_icp
