# No loop closure (the "w/o loop" ablation).
_target_: dlc.loop.base.NoLoopDetector
