# Bare KISS-ICP (kiss_icp.KissICP.register_frame in a plain loop), settings from `odometry`.
# A factory (_partial_): called with the KISS-ICP settings of the `odometry` group.
_target_: dlc.slam.baselines.BareKissICP
_partial_: true
