"""Pose-graph back ends over GTSAM: one ``Pose3`` per keyframe (world_T_lidar).

Factors: a prior on the first keyframe, odometry ``BetweenFactor`` s between consecutive
keyframes, loop ``BetweenFactor`` s under a robust kernel (Cauchy / Huber / ...), optional
``GPSFactor`` s (world-frame positions in metres) and optional IMU preintegration factors
(``imu=``: then every keyframe also has a velocity ``v<k>`` (m/s, world frame) and an IMU bias
``b<k>``, linked by GTSAM ``ImuFactor`` s over the samples between consecutive keyframes and a
bias random walk). Two implementations share one interface:

- :class:`ISAM2Backend` (``backend=isam2``): incremental iSAM2 update per keyframe;
- :class:`BatchPoseGraphBackend` (``backend=posegraph``): Levenberg-Marquardt over the whole
  graph, run after each accepted loop (``optimize_on_loop``) and when the run ends.

Noise sigmas are given as ``(rot_rad, trans_m)``; GTSAM's Pose3 tangent order is
``(rx, ry, rz, tx, ty, tz)``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field

import gtsam
import numpy as np

from dlc.errors import ConfigError
from dlc.slam.imu import hold_intervals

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


@dataclass
class ImuConfig:
    """IMU preintegration noise (``backend.imu``; continuous-time densities as the simulator's
    ``imu`` settings): white noise per sqrt(Hz), bias random walk per sqrt(s), priors on the
    first keyframe's velocity and bias. Gravity points along ``-gravity_direction`` in the
    world frame (or :meth:`Backend.set_gravity`)."""

    gyro_noise: float = 3.0e-4  # rad/s/sqrt(Hz)
    accel_noise: float = 4.0e-3  # m/s^2/sqrt(Hz)
    gyro_bias_walk: float = 4.0e-5  # rad/s/sqrt(s)
    accel_bias_walk: float = 6.0e-3  # m/s^2/sqrt(s)
    gyro_bias_prior: float = 5.0e-3  # rad/s
    accel_bias_prior: float = 0.1  # m/s^2
    velocity_prior: float = 30.0  # m/s: the first keyframe's speed is not known
    integration_sigma: float = 1.0e-4
    gravity_m_s2: float = 9.81
    # "up" in the world frame (the first LiDAR frame: level for a car-mounted sensor) ...
    gravity_direction: list[float] = field(default_factory=lambda: [0.0, 0.0, 1.0])
    gravity_from_start: bool = False  # ... or the mean accelerometer of the first 0.5 s (at rest)
    # roll / pitch sigma of the first pose, so gravity can level it (None: prior_sigmas)
    level_prior_rad: float | None = None


def velocity_key(key: int) -> int:
    """GTSAM key of keyframe ``key``'s velocity."""
    return gtsam.symbol("v", key)


def bias_key(key: int) -> int:
    """GTSAM key of keyframe ``key``'s IMU bias."""
    return gtsam.symbol("b", key)


class Backend(ABC):
    """Interface of every back end: add keyframes, loops and GPS, read optimised poses.

    Args:
        prior_sigmas: ``(rot_rad, trans_m)`` of the prior on the first keyframe.
        odometry_sigmas: default ``(rot_rad, trans_m)`` of odometry factors.
        robust_kernel: ``cauchy``, ``huber``, ``tukey``, ``gemanmcclure``, ``dcs`` or ``none``
            (applied to loop factors only).
        robust_scale: the kernel's scale parameter (in whitened units, i.e. sigmas).
        gps_sigma_m: sigma of GPS factors (metres).
        imu: :class:`ImuConfig` fields to add IMU preintegration factors (None: off).
    """

    def __init__(
        self,
        prior_sigmas: tuple[float, float] = (1e-4, 1e-4),
        odometry_sigmas: tuple[float, float] = (0.002, 0.02),
        robust_kernel: str = "cauchy",
        robust_scale: float = 10.0,
        gps_sigma_m: float = 1.0,
        imu: ImuConfig | dict | None = None,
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
        self.imu = imu if isinstance(imu, ImuConfig | None) else ImuConfig(**dict(imu))
        self._imu_params = None
        if self.imu is not None:
            self.set_gravity(self.imu.gravity_direction)

    # -- IMU ------------------------------------------------------------------------------
    def set_gravity(self, up_direction: np.ndarray) -> None:
        """Set the world frame's "up" (gravity points the other way), e.g. the mean
        accelerometer reading of a resting or steadily moving start in the first LiDAR frame."""
        if self.imu is None:
            raise ValueError("set_gravity needs backend.imu settings")
        up = np.asarray(up_direction, float)
        if up.shape != (3,) or not np.linalg.norm(up) > 0:
            raise ValueError(f"gravity direction must be a non-zero 3-vector, got {up}")
        c = self.imu
        params = gtsam.PreintegrationParams(-c.gravity_m_s2 * up / np.linalg.norm(up))
        params.setGyroscopeCovariance(np.eye(3) * c.gyro_noise**2)
        params.setAccelerometerCovariance(np.eye(3) * c.accel_noise**2)
        params.setIntegrationCovariance(np.eye(3) * c.integration_sigma**2)
        self._imu_params = params

    def _imu_factors(self, prev: int | None, key: int, velocity_guess: np.ndarray,
                     samples: np.ndarray | None, t0: float, t1: float):  # fmt: skip
        """Factors and values of keyframe ``key``'s velocity / bias (and the IMU factor from
        ``prev`` over the samples ``(M, 7)`` covering ``[t0, t1]``, zero-order hold)."""
        c = self.imu
        factors, values = gtsam.NonlinearFactorGraph(), gtsam.Values()
        bias_guess = self.current_bias(prev) if prev is not None else gtsam.imuBias.ConstantBias()
        values.insert(velocity_key(key), np.asarray(velocity_guess, float))
        values.insert(bias_key(key), bias_guess)
        if prev is None or samples is None:
            v_noise = gtsam.noiseModel.Isotropic.Sigma(3, c.velocity_prior)
            v_key = velocity_key(key)
            factors.add(gtsam.PriorFactorVector(v_key, values.atVector(v_key), v_noise))
            sig = [c.accel_bias_prior] * 3 + [c.gyro_bias_prior] * 3
            factors.add(gtsam.PriorFactorConstantBias(bias_key(key), bias_guess,
                        gtsam.noiseModel.Diagonal.Sigmas(np.array(sig))))  # fmt: skip
            return factors, values
        pim = gtsam.PreintegratedImuMeasurements(self._imu_params, bias_guess)
        for sample, dt in zip(*hold_intervals(samples, t0, t1), strict=True):
            pim.integrateMeasurement(sample[4:7], sample[1:4], dt)
        factors.add(gtsam.ImuFactor(prev, velocity_key(prev), key, velocity_key(key),
                                    bias_key(prev), pim))  # fmt: skip
        span = max(t1 - t0, 1e-3)
        walk = [c.accel_bias_walk] * 3 + [c.gyro_bias_walk] * 3
        factors.add(gtsam.BetweenFactorConstantBias(bias_key(prev), bias_key(key),
                    gtsam.imuBias.ConstantBias(),
                    gtsam.noiseModel.Diagonal.Sigmas(np.array(walk) * span**0.5)))  # fmt: skip
        return factors, values

    def current_bias(self, key: int):
        values = self.estimate if self.estimate.exists(bias_key(key)) else self.initial
        return values.atConstantBias(bias_key(key))

    def velocity(self, key: int) -> np.ndarray:
        """Estimated world-frame velocity (m/s) of keyframe ``key`` (IMU factors only)."""
        values = self.estimate if self.estimate.exists(velocity_key(key)) else self.initial
        return np.asarray(values.atVector(velocity_key(key)))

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
        imu: ImuSegment | None = None,
    ) -> None:
        """Add keyframe ``key`` with initial ``world_T_lidar`` guess.

        ``odometry = (previous_key, previous_T_key)`` adds the odometry factor; the first
        keyframe (no odometry) gets the prior. ``sigmas`` overrides the odometry noise. With
        ``backend.imu`` set, ``imu`` holds the samples since the previous keyframe (an
        ``ImuFactor`` links the two; without samples the velocity / bias only get priors).
        """
        if key in self.keys:
            raise ValueError(f"keyframe {key} already in the graph")
        new_factors = gtsam.NonlinearFactorGraph()
        if odometry is None:
            if self.keys:
                raise ValueError(f"keyframe {key} has no odometry factor but is not the first")
            noise = self.prior_noise
            if self.imu is not None and self.imu.level_prior_rad is not None:  # gravity levels it
                sig = np.asarray(self.prior_noise.sigmas(), float).copy()
                sig[:2] = self.imu.level_prior_rad
                noise = gtsam.noiseModel.Diagonal.Sigmas(sig)
            new_factors.add(gtsam.PriorFactorPose3(key, gtsam.Pose3(pose_guess), noise))
        else:
            prev, rel = odometry
            noise = pose_sigmas(*(sigmas or self.odometry_sigmas))
            new_factors.add(gtsam.BetweenFactorPose3(prev, key, gtsam.Pose3(rel), noise))
        new_values = gtsam.Values()
        new_values.insert(key, gtsam.Pose3(pose_guess))
        if self.imu is not None:
            prev = odometry[0] if odometry is not None else None
            seg = imu or ImuSegment(None, 0.0, 0.0, np.zeros(3))
            f, v = self._imu_factors(prev, key, seg.velocity_guess, seg.samples, seg.t0, seg.t1)
            new_factors.push_back(f)
            new_values.insert(v)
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
            if self.imu is not None:
                values.insert(velocity_key(key), self.velocity(key))
                values.insert(bias_key(key), self.current_bias(key))
        return values


@dataclass
class ImuSegment:
    """IMU samples ``(M, 7)`` (t s, gyro rad/s, accel m/s², LiDAR frame) covering the interval
    ``[t0, t1]`` (s) between two keyframes, and the new keyframe's velocity guess (m/s,
    world)."""

    samples: np.ndarray | None
    t0: float
    t1: float
    velocity_guess: np.ndarray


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
            if gtsam.Symbol(key).chr():  # IMU velocity / bias: taken as given
                continue
            guess = values.atPose3(key).matrix()
            if key in self._odometry and self.estimate.exists(self._odometry[key][0]):
                prev, rel = self._odometry[key]
                guess = self.pose(prev) @ rel
            self.initial.insert(key, values.atPose3(key))
            self.estimate.insert(key, gtsam.Pose3(guess))
        extra = gtsam.Values()
        for key in values.keys():
            if gtsam.Symbol(key).chr() == ord("v"):
                extra.insert(key, values.atVector(key))
            elif gtsam.Symbol(key).chr() == ord("b"):
                extra.insert(key, values.atConstantBias(key))
        self.initial.insert(extra)
        self.estimate.insert(extra)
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
