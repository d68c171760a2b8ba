"""Loop-closure training pairs mined from sequences with ground-truth poses.

Per sequence a :class:`KeyframeBank` holds the keyframes (one every ``min_distance`` metres),
their LC-Net inputs and the mined pairs with their OverlapNet overlap and ground-truth yaw:
per query up to ``pairs_per_query`` candidates, the ones closer than ``near_radius`` metres
first (revisits older than ``revisit_gap_s`` before the rest), then ``far_per_query`` between
``near_radius`` and ``search_radius`` (mostly hard negatives). Banks are cached as
two ``.npz`` per sequence: the mined pairs, and the model inputs (cheap to rebuild). With
trailing context (``context_m`` > 0, :mod:`dlc.loop.context`) every keyframe's cloud, for its
input and its overlaps alike, is the description a detector would build: the keyframe merged
with the keyframes of the last ``context_m`` metres.

:class:`LoopPairDataset` samples, per epoch, positives (overlap > ``pos_threshold`` and at
most ``pos_max_distance`` metres apart, the evaluation's loop radius), hard negatives (mined
pairs at least ``neg_min_distance`` apart, or with overlap below ``neg_threshold``; pairs in
between are not used) and random negatives (far apart in the same sequence, or another one).
The query is rotated by a random yaw (a column roll of the range image, or a rotation of the
points) with the yaw label updated accordingly.
Training must only see training sequences (synthetic 10-18); 19 is the validation sequence.

A user's own recording (any :class:`dlc.io.frame.Sequence` with poses: a folder of scans, a
bag) gives one bank, split by time into a training part and a held-back part
(:func:`split_recording`).
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from scipy.spatial import cKDTree
from torch.utils.data import Dataset
from tqdm import tqdm

from dlc.cache import cache_key, save_npz_atomic
from dlc.denoise.base import Denoiser
from dlc.errors import DataError
from dlc.geometry.se3 import inverse
from dlc.io import KittiSequence
from dlc.io.frame import Sequence as ScanSequence
from dlc.keyframes import select_keyframes
from dlc.loop.base import travelled_m
from dlc.loop.context import resolve_context_m, with_context
from dlc.loop.overlap import overlap_with_range, relative_yaw, wrap_angle
from dlc.loop.preprocess import Preprocessor, network_projection
from dlc.loop.range_image import RangeProjection, gt_projection_for, sequence_sensor
from dlc.models.lc_net import LCNetConfig

#: model settings the inputs depend on (the bank cache ignores the rest of the model config)
INPUT_KEYS = ("encoder", "rows", "cols", "channels", "num_points", "max_range")


@dataclass
class KeyframeBank:
    """Keyframes of one sequence with model inputs and mined pairs (indices into the bank)."""

    name: str
    frame_ids: np.ndarray  # (K,) frame indices
    poses: np.ndarray  # (K, 4, 4) world_T_lidar
    times: np.ndarray  # (K,) s
    inputs: np.ndarray  # (K, ...) float16 model inputs
    pairs: np.ndarray  # (P, 2) int64 (query, cand)
    overlaps: np.ndarray  # (P,) float
    yaws: np.ndarray  # (P,) radians, candidate heading in the query frame
    #: (K, ...) float16 inputs of the same keyframes cleaned by a denoiser first, or None
    denoised: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.frame_ids)

    def subset(self, keep: np.ndarray, name: str) -> KeyframeBank:
        """The keyframes where ``keep`` (``bool (K,)``) is set and the pairs between two of
        them, re-indexed; the inputs are the full bank's (descriptions with trailing context
        from every earlier keyframe, as a detector builds them)."""
        keep = np.asarray(keep, dtype=bool)
        new_index = np.cumsum(keep) - 1
        both = keep[self.pairs[:, 0]] & keep[self.pairs[:, 1]] if len(self.pairs) else keep[:0]
        denoised = None if self.denoised is None else self.denoised[keep]
        return KeyframeBank(name, self.frame_ids[keep], self.poses[keep], self.times[keep],
                            self.inputs[keep], new_index[self.pairs[both]].reshape(-1, 2),
                            self.overlaps[both], self.yaws[both], denoised)  # fmt: skip


def open_sequence(root: str | Path | ScanSequence, sequence: str) -> tuple[ScanSequence, str]:
    """``(sequence, path for the cache key)``: ``root`` itself when it is a sequence (a
    user's recording, any :mod:`dlc.io` reader), else ``root/sequences/<sequence>``."""
    if isinstance(root, ScanSequence):
        return root, str(Path(root.path).resolve())
    return KittiSequence(root, sequence), str(Path(root).resolve())


def build_bank(root: str | Path | ScanSequence, sequence: str, pre: Preprocessor,
               gt_projection: RangeProjection, min_distance: float = 2.0,
               search_radius: float = 15.0, pairs_per_query: int = 10, near_radius: float = 6.0,
               far_per_query: int = 4, revisit_gap_s: float = 30.0,
               max_keyframes: int | None = None, cache_dir: str | Path | None = None,
               seed: int = 0, progress: bool = True, context_m: float = 0.0,
               denoiser: Denoiser | None = None) -> KeyframeBank:  # fmt: skip
    """Build (or load from ``cache_dir``) the bank of ``root/sequences/<sequence>`` (or of
    ``root`` itself, a sequence with poses, named ``sequence``): keyframes every
    ``min_distance`` metres, per query ``pairs_per_query`` candidates within ``search_radius``
    metres (``far_per_query`` of them beyond ``near_radius``; revisits are more than
    ``revisit_gap_s`` seconds apart), each described with ``context_m`` metres of trailing
    context."""
    seq, source = open_sequence(root, sequence)
    if seq.poses is None:
        raise DataError(seq.path, "loop-closure training needs ground-truth poses")
    common = dict(root=source, seq=sequence, n=len(seq), md=min_distance,
                  mk=max_keyframes)  # fmt: skip
    if isinstance(root, ScanSequence):  # a recording's poses may be replaced (another SLAM run)
        common["poses"] = cache_key(np.round(seq.poses, 6).tolist())
    if context_m > 0:
        common["context_m"] = float(context_m)
    pair_key = cache_key(
        **common, gt=gt_projection.to_dict(), sr=search_radius, ppq=pairs_per_query,
        near=near_radius, far=far_per_query, gap=revisit_gap_s, seed=seed,
    )  # fmt: skip
    input_key = cache_key(
        **common, inputs={k: getattr(pre.cfg, k) for k in INPUT_KEYS},
        proj=pre.projection.to_dict(),
    )  # fmt: skip
    cache = Path(cache_dir) if cache_dir else None
    pair_path = cache / f"looppairs_{sequence}_{pair_key}.npz" if cache else None
    input_path = cache / f"loopinputs_{sequence}_{input_key}.npz" if cache else None
    denoised_path = None
    if cache and denoiser is not None:
        key = cache_key(inputs=input_key, denoiser=denoiser_key(denoiser))
        denoised_path = cache / f"loopdenoised_{sequence}_{key}.npz"
    kf = select_keyframes(seq.poses, min_distance=min_distance)
    if max_keyframes:
        kf = kf[:max_keyframes]
    poses, times = seq.poses[kf], seq.times[kf]
    have_pairs = pair_path is not None and pair_path.exists()
    have_inputs = input_path is not None and input_path.exists()
    have_denoised = denoiser is None or (denoised_path is not None and denoised_path.exists())
    scans: list[np.ndarray] = []
    if not (have_pairs and have_inputs and have_denoised):
        for i in tqdm(kf, desc=f"keyframes {sequence}", disable=not progress, leave=False):
            scans.append(seq[int(i)].points)
    clouds = with_context(scans, poses, travelled_m(poses), context_m) if scans else []
    denoised = None
    if denoiser is not None and have_denoised:
        denoised = np.load(denoised_path)["inputs"]
    elif denoiser is not None:
        cleaned = [denoiser(c).points for c in tqdm(scans, desc=f"{denoiser.name} {sequence}",
                                                    disable=not progress, leave=False)]  # fmt: skip
        cleaned = with_context(cleaned, poses, travelled_m(poses), context_m)
        denoised = np.stack([pre(c) for c in cleaned]).astype(np.float16)
        if denoised_path is not None:
            save_npz_atomic(denoised_path, inputs=denoised)
    if have_inputs:
        inputs = np.load(input_path)["inputs"]
    else:
        inputs = np.stack([pre(c) for c in clouds]).astype(np.float16)
        if input_path is not None:
            save_npz_atomic(input_path, inputs=inputs)
    if have_pairs:
        z = np.load(pair_path)
        pairs, ovs, yaws = z["pairs"], z["overlaps"], z["yaws"]
    else:
        pairs, ovs, yaws = _mine_pairs(
            clouds, poses, times, gt_projection, search_radius, pairs_per_query, near_radius,
            far_per_query, revisit_gap_s, seed, progress, sequence,
        )  # fmt: skip
        if pair_path is not None:
            save_npz_atomic(pair_path, pairs=pairs, overlaps=ovs, yaws=yaws)
    return KeyframeBank(sequence, kf.astype(np.int64), poses, times, inputs, pairs, ovs, yaws,
                        denoised)  # fmt: skip


def denoiser_key(denoiser: Denoiser) -> str:
    """Cache key of what ``denoiser`` does: its class, its scalar settings (threshold, voxel,
    ...) and the content of the checkpoint file it loaded (its ``source``), if any."""
    scalar = (bool, int, float, str, type(None))
    settings = {k: v for k, v in vars(denoiser).items()
                if not k.startswith("_") and isinstance(v, scalar)}  # fmt: skip
    source = Path(str(settings.pop("source", "")))
    if source.is_file():
        settings["checkpoint_sha1"] = hashlib.sha1(source.read_bytes()).hexdigest()
    return cache_key(kind=type(denoiser).__name__, **settings)


def _mine_pairs(
    clouds, poses, times, gt_projection, search_radius, pairs_per_query, near_radius,
    far_per_query, revisit_gap_s, seed, progress, sequence,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
    """(pairs (P, 2), overlaps (P,), yaws (P,)) of one sequence's keyframes."""
    gt_images = [gt_projection.project(c)["range"] for c in clouds]
    rng = np.random.default_rng(seed)
    tree = cKDTree(poses[:, :3, 3])
    pairs, ovs, yaws = [], [], []
    for q in tqdm(range(len(clouds)), desc=f"pairs {sequence}", disable=not progress, leave=False):
        near = np.asarray(tree.query_ball_point(poses[q, :3, 3], search_radius), dtype=np.int64)
        near = near[near != q]
        if len(near) == 0:
            continue
        d = np.linalg.norm(poses[near, :3, 3] - poses[q, :3, 3], axis=1)
        revisit = np.abs(times[near] - times[q]) > revisit_gap_s
        close = d < near_radius
        # Close pairs (mostly positives), revisits first; then a few farther ones (negatives).
        chosen = np.concatenate(
            [rng.permutation(near[close & revisit]), rng.permutation(near[close & ~revisit])]
        )[: pairs_per_query - far_per_query]
        chosen = np.concatenate([chosen, rng.permutation(near[~close])[:far_per_query]])
        for c in chosen:
            q_T_c = inverse(poses[q]) @ poses[c]
            ovs.append(overlap_with_range(gt_images[q], clouds[int(c)], q_T_c, gt_projection))
            pairs.append((q, int(c)))
            yaws.append(float(relative_yaw(poses[q], poses[c])))
    return (
        np.asarray(pairs, dtype=np.int64).reshape(-1, 2),
        np.asarray(ovs, dtype=np.float32),
        np.asarray(yaws, dtype=np.float32),
    )


class LoopPairDataset(Dataset):
    """Pairs for LC-Net training or validation; items are dicts of tensors:
    ``query``, ``cand`` (model inputs), ``label`` (1 = overlap > pos_threshold), ``yaw``
    (radians), ``overlap``."""

    def __init__(self, banks: Sequence[KeyframeBank], encoder: str, yaw_cols: int,
                 epoch_size: int = 4096, pos_fraction: float = 0.5, hard_fraction: float = 0.25,
                 pos_threshold: float = 0.3, neg_threshold: float = 0.15,
                 pos_max_distance: float = 4.0, neg_min_distance: float = 8.0,
                 far_distance: float = 40.0, yaw_augment: bool = True, seed: int = 0,
                 fixed: bool = False, denoised_fraction: float = 0.0):  # fmt: skip
        """``denoised_fraction``: the probability that the query, and independently the
        candidate, is taken from a bank's denoised inputs (:attr:`KeyframeBank.denoised`)
        where it has them."""
        self.banks = [b for b in banks if len(b) > 0]
        self.denoised_fraction = float(denoised_fraction)
        self.encoder, self.yaw_cols = encoder, int(yaw_cols)
        self.epoch_size = int(epoch_size)
        self.pos_fraction, self.hard_fraction = pos_fraction, hard_fraction
        self.pos_threshold, self.neg_threshold = pos_threshold, neg_threshold
        self.far_distance = far_distance
        self.yaw_augment, self.seed, self.fixed = yaw_augment, seed, fixed
        self.epoch = 0
        self.pos, self.hard = [], []
        for b in self.banks:
            d = np.linalg.norm(
                b.poses[b.pairs[:, 0], :3, 3] - b.poses[b.pairs[:, 1], :3, 3], axis=1
            )
            pos = (b.overlaps > pos_threshold) & (d <= pos_max_distance)
            self.pos.append(np.flatnonzero(pos))
            self.hard.append(
                np.flatnonzero(~pos & ((d >= neg_min_distance) | (b.overlaps < neg_threshold)))
            )
        if sum(len(p) for p in self.pos) == 0:
            raise DataError(
                ",".join(b.name for b in self.banks), "no positive pairs (overlap) were mined"
            )

    def set_epoch(self, epoch: int) -> None:
        self.epoch = int(epoch)

    def __len__(self) -> int:
        return self.epoch_size

    def _random_negative(self, rng: np.random.Generator, bi: int) -> tuple[int, int, int, int]:
        b = self.banks[bi]
        q = int(rng.integers(len(b)))
        if len(self.banks) > 1 and rng.random() < 0.3:
            bj = int(rng.choice([j for j in range(len(self.banks)) if j != bi]))
            return bi, q, bj, int(rng.integers(len(self.banks[bj])))
        d = np.linalg.norm(b.poses[:, :3, 3] - b.poses[q, :3, 3], axis=1)
        far = np.flatnonzero(d > self.far_distance)
        if len(far) == 0:
            bj = (bi + 1) % len(self.banks)
            return bi, q, bj, int(rng.integers(len(self.banks[bj])))
        return bi, q, bi, int(rng.choice(far))

    def _input(self, rng: np.random.Generator, bank: int, keyframe: int) -> np.ndarray:
        """The input of one keyframe: its denoised one with ``denoised_fraction`` (no draw
        without denoised inputs, so such runs sample as before)."""
        b = self.banks[bank]
        if b.denoised is not None and self.denoised_fraction > 0:
            if rng.random() < self.denoised_fraction:
                return b.denoised[keyframe]
        return b.inputs[keyframe]

    def __getitem__(self, i: int) -> dict[str, torch.Tensor]:
        epoch = 0 if self.fixed else self.epoch
        rng = np.random.default_rng([self.seed, epoch, int(i)])
        u = rng.random()
        bi = int(rng.integers(len(self.banks)))
        if u < self.pos_fraction:
            cand_banks = [j for j in range(len(self.banks)) if len(self.pos[j])]
            bi = int(rng.choice(cand_banks))
            p = int(rng.choice(self.pos[bi]))
        elif u < self.pos_fraction + self.hard_fraction and len(self.hard[bi]):
            p = int(rng.choice(self.hard[bi]))
        else:
            p = -1
        if p >= 0:
            bq = bc = bi
            q, c = self.banks[bi].pairs[p]
            ov, yaw = float(self.banks[bi].overlaps[p]), float(self.banks[bi].yaws[p])
            label = float(u < self.pos_fraction)
        else:
            bq, q, bc, c = self._random_negative(rng, bi)
            ov, yaw, label = 0.0, 0.0, 0.0
            if bq == bc:
                yaw = float(relative_yaw(self.banks[bq].poses[q], self.banks[bq].poses[c]))
        xq, xc = self._input(rng, bq, q), self._input(rng, bc, c)
        xq = xq.astype(np.float32)
        if self.yaw_augment:
            shift = int(rng.integers(self.yaw_cols))
            xq = Preprocessor.rotate_input(xq, self.encoder, shift, self.yaw_cols)
            yaw = float(wrap_angle(yaw + 2 * np.pi * shift / self.yaw_cols))
        return {
            "query": torch.from_numpy(np.ascontiguousarray(xq)),
            "cand": torch.from_numpy(xc.astype(np.float32)),
            "label": torch.tensor(label),
            "yaw": torch.tensor(yaw, dtype=torch.float32),
            "overlap": torch.tensor(ov, dtype=torch.float32),
        }


def sequence_bank(
    root: str | Path | ScanSequence,
    name: str,
    model_cfg: LCNetConfig,
    sensor: Mapping[str, Any],
    gt_size: tuple[int | None, int | None],
    cfg: Mapping[str, Any],
    cache_dir: str | Path | None,
) -> tuple[KeyframeBank, RangeProjection]:
    """The bank of one sequence (``root/sequences/<name>``, or ``root`` itself when it is a
    sequence) with mining settings from ``cfg`` (``configs/train/loopnet/data``), and the
    network's projection it was built with. Its inputs and overlap ground truth use its own
    sensor (simulator ``meta.yaml``, else ``sensor``; ``sensor=auto``: inferred from the first
    scan, as :class:`~dlc.loop.lcnet.LCNetDetector` does on its first keyframe): the network's
    grid over that sensor's vertical field of view, as the detector projects with
    ``projection=sensor``; its trailing context is ``cfg["context_m"]`` resolved for that
    sensor (``auto``: by its horizontal field of view,
    :func:`dlc.loop.context.resolve_context_m`)."""
    seq, _ = open_sequence(root, name)
    seq_sensor = sequence_sensor(seq, sensor)
    first = seq[0].points
    context_m = resolve_context_m(cfg.get("context_m", 0.0), seq_sensor)
    if context_m is None:  # auto without the sensor's fov_h_deg: look at a scan
        context_m = resolve_context_m("auto", seq_sensor, first)
    projection = network_projection(seq_sensor, model_cfg, sample_points=first)
    bank = build_bank(
        seq if isinstance(root, ScanSequence) else root,
        str(name),
        Preprocessor(model_cfg, projection),
        gt_projection_for(seq, sensor, *gt_size, sample_points=first),
        min_distance=float(cfg.get("min_distance", 2.0)),
        search_radius=float(cfg.get("search_radius", 15.0)),
        pairs_per_query=int(cfg.get("pairs_per_query", 10)),
        near_radius=float(cfg.get("near_radius", 6.0)),
        far_per_query=int(cfg.get("far_per_query", 4)),
        revisit_gap_s=float(cfg.get("revisit_gap_s", 30.0)),
        max_keyframes=cfg.get("max_keyframes"),
        cache_dir=cache_dir,
        context_m=context_m,
        denoiser=cfg.get("denoiser"),
    )  # fmt: skip
    return bank, projection


def banks_from_config(
    root: str | Path,
    sequences: Sequence[str],
    model_cfg: LCNetConfig,
    sensor: Mapping[str, Any],
    gt_size: tuple[int | None, int | None],
    cfg: Mapping[str, Any],
    cache_dir: str | Path | None,
) -> list[KeyframeBank]:
    """One bank per sequence of ``root`` (:func:`sequence_bank`)."""
    return [
        sequence_bank(root, str(s), model_cfg, sensor, gt_size, cfg, cache_dir)[0]
        for s in sequences
    ]


# -- a user's recording: one bank, split into training and a held-back part -------------------
@dataclass
class RecordingSplit:
    """A recording's keyframes split for fine-tuning (masks ``bool (K,)`` over the bank).

    ``held_back``: the last ``val_fraction`` of the keyframes (in time), the queries that
    validate. ``excluded``: earlier keyframes closer than ``holdout_m`` to a held-back one (the
    held-back queries' revisit partners and the stretch just before the split), left out of
    training so that no held-back place is learnt. ``train``: the rest. The validation bank is
    ``held_back | excluded``. ``*_revisits``: queries with a revisit (an older keyframe within
    the loop radius, more than the revisit gap earlier and more than ``min_travelled_m`` back
    along the trajectory) among the training keyframes, and held-back queries with one among
    every earlier keyframe."""

    train: np.ndarray
    held_back: np.ndarray
    excluded: np.ndarray
    train_revisits: int
    held_back_revisits: int

    @property
    def validation(self) -> np.ndarray:
        return self.held_back | self.excluded


def revisit_queries(poses: np.ndarray, times: np.ndarray, among: np.ndarray, radius_m: float,
                    gap_s: float, min_travelled_m: float) -> np.ndarray:  # fmt: skip
    """``bool (K,)``: keyframes with an older keyframe of ``among`` (mask) within ``radius_m``
    (positions of world_T_lidar ``poses``), more than ``gap_s`` seconds and
    ``min_travelled_m`` metres of travel before it (the loop definition of the evaluation's
    ground truth, :func:`dlc.eval.loop_ground_truth.distance_ground_truth`)."""
    pos = poses[:, :3, 3]
    travelled = travelled_m(poses)
    tree = cKDTree(pos)
    out = np.zeros(len(poses), dtype=bool)
    for q in range(len(poses)):
        near = np.asarray(tree.query_ball_point(pos[q], radius_m), dtype=np.int64)
        near = near[among[near]]
        out[q] = bool(np.any((times[near] < times[q] - gap_s)
                             & (travelled[near] < travelled[q] - min_travelled_m)))  # fmt: skip
    return out


def split_recording(poses: np.ndarray, times: np.ndarray, val_fraction: float,
                    holdout_m: float, radius_m: float, gap_s: float,
                    min_travelled_m: float) -> RecordingSplit:  # fmt: skip
    """The split of :class:`RecordingSplit` for keyframes with ``poses`` ``(K, 4, 4)``
    (world_T_lidar, metres) and ``times`` ``(K,)`` (s) in trajectory order."""
    k = len(poses)
    held_back = np.zeros(k, dtype=bool)
    n_held = int(round(k * float(val_fraction)))
    if n_held > 0:
        held_back[k - n_held :] = True
    pos = poses[:, :3, 3]
    excluded = np.zeros(k, dtype=bool)
    if held_back.any():
        d, _ = cKDTree(pos[held_back]).query(pos, distance_upper_bound=holdout_m)
        excluded = np.isfinite(d) & ~held_back
    train = ~held_back & ~excluded
    everything = np.ones(k, dtype=bool)
    return RecordingSplit(
        train=train,
        held_back=held_back,
        excluded=excluded,
        train_revisits=int((revisit_queries(poses, times, train, radius_m, gap_s,
                                            min_travelled_m) & train).sum()),
        held_back_revisits=int((revisit_queries(poses, times, everything, radius_m, gap_s,
                                                min_travelled_m) & held_back).sum()),
    )  # fmt: skip


def check_split(split: RecordingSplit, path: str | Path, min_keyframes: int,
                min_train_revisits: int, min_held_back_revisits: int,
                gap_s: float) -> None:  # fmt: skip
    """Refuse a split with too few training keyframes or revisits on either side: one
    :class:`~dlc.errors.DataError` naming the recording and what to change."""
    n = len(split.train)
    n_train, n_held = int(split.train.sum()), int(split.held_back.sum())
    counts = (
        f"{n} keyframes: {n_train} train, {n_held} held back, {int(split.excluded.sum())} "
        f"left out near the held-back ones; revisits: {split.train_revisits} in training, "
        f"{split.held_back_revisits} held back"
    )
    if n_train < min_keyframes or n_held < 2:
        raise DataError(path, (
            f"too short to fine-tune on ({counts}; at least data.min_keyframes={min_keyframes} "
            "training keyframes are needed): record a longer trajectory, or set "
            "data.min_distance lower for more keyframes"
        ))  # fmt: skip
    revisit = f"places it saw more than data.revisit_gap_s={gap_s:g} s earlier"
    if split.held_back_revisits < min_held_back_revisits:
        raise DataError(path, (
            f"too few revisits in the held-back part to validate loops on ({counts}; "
            f"data.min_held_back_revisits={min_held_back_revisits}): the end of the recording "
            f"must come back to {revisit}; record a path that does, or hold back more with "
            "data.val_fraction"
        ))  # fmt: skip
    if split.train_revisits < min_train_revisits:
        raise DataError(path, (
            f"too few revisits in the training part to learn loops from ({counts}; "
            f"data.min_train_revisits={min_train_revisits}): the recording must also come back "
            f"to {revisit} before the held-back part; record a path that returns to earlier "
            "places more than once, hold back less with data.val_fraction, or set "
            "data.min_train_revisits=0 to learn from same-pass pairs alone"
        ))  # fmt: skip
