"""Pose-graph back ends over GTSAM: one ``Pose3`` per keyframe (world_T_lidar).

Factors: a prior on the first keyframe, odometry ``BetweenFactor`` s between consecutive
keyframes, loop ``BetweenFactor`` s under a robust kernel (Cauchy / Huber / ...), and optional
``GPSFactor`` s (world-frame positions in metres). Two implementations share one interface:

- :class:`ISAM2Backend` (``backend=isam2``): incremental iSAM2 update per keyframe;
- :class:`BatchPoseGraphBackend` (``backend=posegraph``): Levenberg-Marquardt over the whole
  graph, run after each accepted loop (``optimize_on_loop``) and when the run ends.

Noise sigmas are given as ``(rot_rad, trans_m)``; GTSAM's Pose3 tangent order is
``(rx, ry, rz, tx, ty, tz)``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import gtsam
import numpy as np

from dlc.errors import ConfigError

ROBUST_KERNELS = {
    "cauchy": gtsam.noiseModel.mEstimator.Cauchy,
    "huber": gtsam.noiseModel.mEstimator.Huber,
    "tukey": gtsam.noiseModel.mEstimator.Tukey,
    "gemanmcclure": gtsam.noiseModel.mEstimator.GemanMcClure,
    "dcs": gtsam.noiseModel.mEstimator.DCS,
}


def pose_sigmas(rot_rad: float, trans_m: float) -> gtsam.noiseModel.Diagonal:
    """Diagonal Pose3 noise with the same sigma on the three rotation / translation axes."""
    return gtsam.noiseModel.Diagonal.Sigmas(np.array([rot_rad] * 3 + [trans_m] * 3, dtype=float))


@dataclass
class LoopConstraint:
    """An accepted loop: ``query_T_candidate`` measured by registration (metres, radians)."""

    query: int
    candidate: int
    query_T_candidate: np.ndarray
    rot_sigma_rad: float = 0.02
    trans_sigma_m: float = 0.1


class Backend(ABC):
    """Interface of every back end: add keyframes, loops and GPS, read optimised poses.

    Args:
        prior_sigmas: ``(rot_rad, trans_m)`` of the prior on the first keyframe.
        odometry_sigmas: default ``(rot_rad, trans_m)`` of odometry factors.
        robust_kernel: ``cauchy``, ``huber``, ``tukey``, ``gemanmcclure``, ``dcs`` or ``none``
            (applied to loop factors only).
        robust_scale: the kernel's scale parameter (in whitened units, i.e. sigmas).
        gps_sigma_m: sigma of GPS factors (metres).
    """

    def __init__(
        self,
        prior_sigmas: tuple[float, float] = (1e-4, 1e-4),
        odometry_sigmas: tuple[float, float] = (0.002, 0.02),
        robust_kernel: str = "cauchy",
        robust_scale: float = 10.0,
        gps_sigma_m: float = 1.0,
    ):
        kernel = robust_kernel.lower()
        if kernel != "none" and kernel not in ROBUST_KERNELS:
            raise ConfigError(
                f"backend.robust_kernel={robust_kernel!r} is unknown; "
                f"choose one of {sorted(ROBUST_KERNELS)} or 'none'"
            )
        self.kernel = kernel
        self.robust_scale = float(robust_scale)
        self.prior_noise = pose_sigmas(*prior_sigmas)
        self.odometry_sigmas = tuple(odometry_sigmas)
        self.gps_noise = gtsam.noiseModel.Isotropic.Sigma(3, gps_sigma_m)
        self.graph = gtsam.NonlinearFactorGraph()  # every factor, for batch solves and export
        self.initial = gtsam.Values()
        self.estimate = gtsam.Values()
        self.loops: list[LoopConstraint] = []
        self.keys: list[int] = []

    # -- building the graph ---------------------------------------------------------------
    def loop_noise(self, rot_sigma_rad: float, trans_sigma_m: float):
        base = pose_sigmas(rot_sigma_rad, trans_sigma_m)
        if self.kernel == "none":
            return base
        return gtsam.noiseModel.Robust.Create(
            ROBUST_KERNELS[self.kernel].Create(self.robust_scale), base
        )

    def add_keyframe(
        self,
        key: int,
        pose_guess: np.ndarray,
        odometry: tuple[int, np.ndarray] | None = None,
        sigmas: tuple[float, float] | None = None,
    ) -> None:
        """Add keyframe ``key`` with initial ``world_T_lidar`` guess.

        ``odometry = (previous_key, previous_T_key)`` adds the odometry factor; the first
        keyframe (no odometry) gets the prior. ``sigmas`` overrides the odometry noise.
        """
        if key in self.keys:
            raise ValueError(f"keyframe {key} already in the graph")
        new_factors = gtsam.NonlinearFactorGraph()
        if odometry is None:
            if self.keys:
                raise ValueError(f"keyframe {key} has no odometry factor but is not the first")
            new_factors.add(gtsam.PriorFactorPose3(key, gtsam.Pose3(pose_guess), self.prior_noise))
        else:
            prev, rel = odometry
            noise = pose_sigmas(*(sigmas or self.odometry_sigmas))
            new_factors.add(gtsam.BetweenFactorPose3(prev, key, gtsam.Pose3(rel), noise))
        new_values = gtsam.Values()
        new_values.insert(key, gtsam.Pose3(pose_guess))
        self.keys.append(key)
        self._add(new_factors, new_values, is_loop=False)

    def add_loop(self, loop: LoopConstraint) -> None:
        """Add an accepted loop factor (robust kernel); the estimate updates per implementation."""
        for key in (loop.query, loop.candidate):
            if key not in self.keys:
                raise ValueError(f"loop refers to keyframe {key}, which is not in the graph")
        factors = gtsam.NonlinearFactorGraph()
        factors.add(
            gtsam.BetweenFactorPose3(
                loop.query,
                loop.candidate,
                gtsam.Pose3(loop.query_T_candidate),
                self.loop_noise(loop.rot_sigma_rad, loop.trans_sigma_m),
            )
        )
        self.loops.append(loop)
        self._add(factors, gtsam.Values(), is_loop=True)

    def add_gps(self, key: int, position_m: np.ndarray) -> None:
        """Add a GPS factor: world-frame position (metres) of keyframe ``key``."""
        factors = gtsam.NonlinearFactorGraph()
        factors.add(
            gtsam.GPSFactor(key, gtsam.Point3(*np.asarray(position_m, float)), self.gps_noise)
        )
        self._add(factors, gtsam.Values(), is_loop=False)

    @abstractmethod
    def _add(self, factors: gtsam.NonlinearFactorGraph, values: gtsam.Values, is_loop: bool):
        """Take new factors / values into the graph and update the estimate as appropriate."""

    def finish(self) -> None:
        """Final optimisation when the run ends (no-op where the estimate is current)."""
        return None

    # -- reading the estimate -------------------------------------------------------------
    def pose(self, key: int) -> np.ndarray:
        """Optimised ``world_T_lidar`` of keyframe ``key`` (``float64 (4, 4)``)."""
        values = self.estimate if self.estimate.exists(key) else self.initial
        return values.atPose3(key).matrix()

    def poses(self) -> dict[int, np.ndarray]:
        """All keyframe poses, ``{key: world_T_lidar}``."""
        return {key: self.pose(key) for key in self.keys}

    def error(self) -> float:
        """Total graph error at the current estimate."""
        return float(self.graph.error(self.current_values()))

    def current_values(self) -> gtsam.Values:
        values = gtsam.Values()
        for key in self.keys:
            values.insert(key, gtsam.Pose3(self.pose(key)))
        return values


class ISAM2Backend(Backend):
    """Incremental smoothing (iSAM2): every new keyframe or loop triggers one update.

    Args:
        relinearize_threshold: iSAM2's relinearisation threshold.
        extra_updates_on_loop: additional ``update()`` calls after a loop factor (it often
            takes a few iterations for a loop to propagate through the whole chain).
    """

    def __init__(
        self, relinearize_threshold: float = 0.01, extra_updates_on_loop: int = 3, **kwargs
    ):
        super().__init__(**kwargs)
        params = gtsam.ISAM2Params()
        params.setRelinearizeThreshold(relinearize_threshold)
        params.relinearizeSkip = 1
        self.isam = gtsam.ISAM2(params)
        self.extra_updates_on_loop = extra_updates_on_loop

    def _add(self, factors, values, is_loop):
        for i in range(factors.size()):
            self.graph.add(factors.at(i))
        self.initial.insert(values)
        self.isam.update(factors, values)
        if is_loop:
            for _ in range(self.extra_updates_on_loop):
                self.isam.update()
        self.estimate = self.isam.calculateEstimate()


class BatchPoseGraphBackend(Backend):
    """Batch pose graph solved with Levenberg-Marquardt.

    Between solves, new keyframes are chained onto the last optimised pose with their
    odometry, so :meth:`pose` always returns a consistent trajectory.

    Args:
        optimize_on_loop: re-solve the whole graph after each accepted loop.
        max_iterations: LM iteration cap per solve.
    """

    def __init__(self, optimize_on_loop: bool = True, max_iterations: int = 100, **kwargs):
        super().__init__(**kwargs)
        self.optimize_on_loop = optimize_on_loop
        self.max_iterations = max_iterations
        self._odometry: dict[int, tuple[int, np.ndarray]] = {}

    def _add(self, factors, values, is_loop):
        for i in range(factors.size()):
            factor = factors.at(i)
            self.graph.add(factor)
            if isinstance(factor, gtsam.BetweenFactorPose3) and not is_loop:
                k1, k2 = factor.keys()
                self._odometry[k2] = (k1, factor.measured().matrix())
        for key in values.keys():
            guess = values.atPose3(key).matrix()
            if key in self._odometry and self.estimate.exists(self._odometry[key][0]):
                prev, rel = self._odometry[key]
                guess = self.pose(prev) @ rel
            self.initial.insert(key, values.atPose3(key))
            self.estimate.insert(key, gtsam.Pose3(guess))
        if is_loop and self.optimize_on_loop:
            self.optimize()

    def optimize(self) -> None:
        """Solve the whole graph from the current estimate."""
        params = gtsam.LevenbergMarquardtParams()
        params.setMaxIterations(self.max_iterations)
        self.estimate = gtsam.LevenbergMarquardtOptimizer(
            self.graph, self.current_values(), params
        ).optimize()

    def finish(self) -> None:
        self.optimize()
