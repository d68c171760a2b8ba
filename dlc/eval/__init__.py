"""Evaluation, the top layer: odometry metrics (KITTI devkit protocol, ATE, RPE), loop ground
truth and metrics, denoising metrics, and the functions the scripts call
(:func:`dlc.eval.loop_closure.evaluate`, :func:`dlc.eval.denoising.evaluate`,
:func:`dlc.eval.paper_tables.make_tables`, :func:`dlc.eval.trajectory_files.evaluate`,
:func:`dlc.eval.demo.run`)."""
