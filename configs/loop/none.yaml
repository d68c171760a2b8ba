# No loop closure (the "w/o loop" ablation).
_target_: dlc.loop.base.NoLoopDetector
_partial_: true            # a factory: the SLAM stage / evaluation call it with sensor=
