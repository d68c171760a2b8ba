"""Fine-tune on your own recording (``scripts/finetune_recording.py``).

One job for a user's recording with poses (``dataset=generic`` / ``dataset=rosbag`` with
``dataset.poses=``, e.g. another SLAM system's trajectory):

1. LC-Net is fine-tuned on the recording's training part (``train.py loopnet
   experiment=finetune_recording``: :class:`dlc.train.loopnet_task.RecordingLoopData` mines the
   pairs and splits the recording, :func:`dlc.train.run.train` runs the one Trainer from the
   shipped checkpoint for the sensor's field of view) and exported to ``OUT/lc_net.pt``;
2. the shipped LC-Net (``configs/loop/<finetune.loop>``, as run_slam runs it) and the
   fine-tuned one are scored on the held-back part: keyframes every ``data.min_distance`` m of
   the poses, every keyframe queried in order against all earlier ones (as a SLAM run does),
   F1max / recall@1 over the held-back queries only (loops within ``data.pos_max_distance`` m,
   more than ``data.revisit_gap_s`` s and ``data.min_travelled_m`` m earlier);
3. the fine-tuned LC-Net's best ``finetune.candidates_per_query`` candidates of every
   held-back query (the runners-up give the false candidates a recording of revisits alone
   lacks) are registered as the loop closer does (query cloud against the candidate's
   neighbourhood map, seeded with the detector's yaw) and the verification thresholds are
   chosen on them (:func:`dlc.eval.slam_loops.choose_thresholds`: most true candidates with
   at most ``finetune.max_false`` false, never below the configured thresholds), without a
   denoiser and with D-Net at each of its checkpoint's operating points; D-Net's operating
   point is the one whose cleaned clouds let the most true candidates through at that bound
   (ties: the checkpoint's own threshold);
4. ``OUT/results.md`` / ``results.json`` hold the figures side by side, and the run_slam
   overrides that use them are printed.

Shipped checkpoints are never written: the output folder is ``out_dir`` (not under
``checkpoints/``).
"""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
from hydra.utils import instantiate, to_absolute_path
from omegaconf import DictConfig, OmegaConf
from tqdm import tqdm

from dlc.checkpoint import export_weights
from dlc.errors import ConfigError
from dlc.eval.loop_detection import keyframes_from_ground_truth, make_detector, run_detector
from dlc.eval.loop_ground_truth import LoopGroundTruth, distance_ground_truth
from dlc.eval.loop_metrics import Detections, sequence_metrics
from dlc.eval.script_config import compose_option
from dlc.eval.slam_loops import choose_thresholds
from dlc.geometry.se3 import inverse
from dlc.keyframes import Keyframe
from dlc.loop.base import LoopCandidate
from dlc.markdown import markdown_table
from dlc.slam.keyframe_history import KeyframeHistory
from dlc.slam.loop_closer import register_candidate
from dlc.slam.verification import LoopVerifier

#: the folder of the shipped checkpoints, never an output folder here
CHECKPOINTS = "checkpoints"
#: the held-back figures kept per LC-Net (:func:`dlc.eval.loop_metrics.sequence_metrics`)
LOOP_KEYS = ("queries", "loops", "f1_max", "f1_max_threshold", "recall_at_1",
             "recall_at_100_precision")  # fmt: skip


def check_out_dir(cfg: DictConfig) -> None:
    """Refuse an ``out_dir`` inside the repository's ``checkpoints/`` (the shipped,
    simulator-trained networks stay as they are)."""
    out = Path(to_absolute_path(str(cfg.out_dir))).resolve()
    shipped = Path(to_absolute_path(CHECKPOINTS)).resolve()
    if out == shipped or shipped in out.parents:
        raise ConfigError(
            f"out_dir={cfg.out_dir}: inside {shipped}, where the shipped checkpoints live; "
            "set out_dir to another folder (default outputs/finetune_recording/<time>)"
        )


def check_config(cfg: DictConfig) -> None:
    """What can be refused before anything runs: the output folder and missing poses."""
    check_out_dir(cfg)
    if OmegaConf.select(cfg, "dataset.poses") is None:
        raise ConfigError(
            "dataset.poses is not set: fine-tuning mines its pairs from the recording's poses; "
            "set dataset.poses=PATH (world_T_lidar, KITTI 3x4 rows or TUM, e.g. another SLAM "
            "system's trajectory of this recording)"
        )


def finetune_recording(cfg: DictConfig) -> dict:
    """The job: fine-tune, score, choose thresholds, write the results (module docstring)."""
    from dlc.train.run import train

    check_config(cfg)
    out_dir = Path(to_absolute_path(str(cfg.out_dir)))
    summary = train(cfg, out_dir)
    return report(cfg, out_dir, summary)


def held_back_metrics(det: Detections, gt: LoopGroundTruth, held_back: np.ndarray) -> dict:
    """:func:`~dlc.eval.loop_metrics.sequence_metrics` over the ``held_back`` queries only
    (the others get no candidate and no loop; the database is every earlier keyframe)."""
    det = replace(det, score=np.where(held_back, det.score, -np.inf))
    gt = replace(gt, positives=[p if h else p[:0] for p, h in zip(gt.positives, held_back,
                                                                   strict=True)])  # fmt: skip
    return {**sequence_metrics(det, gt, None), "queries": int(held_back.sum())}


def loop_detector(cfg: DictConfig, sensor: dict, checkpoint: str | None):
    """The ``configs/loop/<finetune.loop>`` detector as run_slam builds it, with the
    recording's candidate exclusion, and with ``checkpoint`` for every field of view (None:
    the option's own checkpoints)."""
    data = cfg.data
    overrides = {"min_time_gap_s": data.revisit_gap_s, "min_travelled_m": data.min_travelled_m}
    if checkpoint is not None:
        overrides.update(checkpoint=checkpoint, narrow_fov_checkpoint=checkpoint)
    return make_detector(compose_option("loop", str(cfg.finetune.loop), overrides), sensor)


def verified_candidates(
    kfs: list[Keyframe],
    clouds: dict[int, np.ndarray],
    pairs: list[tuple[int, int, float]],
    verifier: LoopVerifier,
    neighbors: int,
    desc: str,
    progress: bool = True,
) -> np.ndarray:
    """``(n, 5)`` ground-truth distance (m), fitness, structure fitness, rmse (m) and
    registered distance (m) of candidate ``pairs`` ``(query, candidate, yaw)`` (keyframe
    indices, radians), registered as :class:`dlc.slam.loop_closer.LoopCloser` does
    (:func:`dlc.slam.loop_closer.register_candidate`: the query's cloud against the
    candidate's and ``neighbors`` keyframes' on either side, ``clouds``: keyframe index ->
    LiDAR-frame points, seeded with the detector's yaw and the poses' relative pose, joined to
    the keyframe it registers nearest to); poses are the recording's."""
    history = KeyframeHistory()
    for k in sorted(clouds):
        history.add(Keyframe.of_cloud(k, kfs[k].pose, clouds[k], kfs[k].frame_index,
                                      kfs[k].time))  # fmt: skip
    rows = []
    for q, c, yaw in tqdm(pairs, desc=desc, disable=not progress, leave=False):
        guess = inverse(kfs[c].pose) @ kfs[q].pose
        res, joined, _ = register_candidate(verifier, clouds[q], LoopCandidate(c, 0.0, yaw),
                                            history, neighbors, guess)  # fmt: skip
        distance = float(np.linalg.norm(kfs[q].pose[:3, 3] - kfs[joined].pose[:3, 3]))
        rows.append((distance, res.fitness, res.structure_fitness, res.rmse_m, res.apart_m))
    return np.asarray(rows, dtype=float).reshape(-1, 5)


def thresholds_on(data: np.ndarray, verifier: LoopVerifier, radius_m: float,
                  max_false: int) -> dict:  # fmt: skip
    """The verification choice on verified candidates ``data`` (:func:`verified_candidates`):
    the configured thresholds' true / false accepts, and :func:`choose_thresholds`' raised to
    the configured ones where lower (None when the candidates are not both true and false:
    nothing to separate)."""
    if verifier.max_translation_m is not None:  # rejected whatever the thresholds
        data = data[data[:, 4] <= verifier.max_translation_m]
    true = data[:, 0] <= radius_m
    ok = (data[:, 1] >= verifier.min_fitness) & (data[:, 2] >= verifier.min_structure_fitness)
    out = {
        "candidates": len(data),
        "true": int(true.sum()),
        "configured": {
            "min_fitness": verifier.min_fitness,
            "min_structure_fitness": verifier.min_structure_fitness,
            "true_accepted": int((ok & true).sum()),
            "false_accepted": int((ok & ~true).sum()),
        },  # fmt: skip
        "chosen": None,
    }
    if true.any() and not true.all():
        f, s, _, _ = choose_thresholds(data, true, max_false)
        # never looser than configured: a few false candidates of one recording do not show
        # that looser thresholds are safe (a sensor's thresholds, too, only tighten them)
        f, s = max(f, verifier.min_fitness), max(s, verifier.min_structure_fitness)
        ok = (data[:, 1] >= f) & (data[:, 2] >= s)
        out["chosen"] = {"min_fitness": f, "min_structure_fitness": s,
                         "true_accepted": int((ok & true).sum()),
                         "false_accepted": int((ok & ~true).sum())}  # fmt: skip
    return out


def denoiser_options(cfg: DictConfig) -> tuple[object | None, dict[str, float], str | None]:
    """``(denoiser with every point kept, name -> threshold, the checkpoint's own choice)``
    of ``finetune.denoiser`` (a D-Net option of configs/denoiser): its checkpoint's operating
    points, or its one threshold; ``(None, {}, None)`` for ``none``."""
    name = str(cfg.finetune.denoiser)
    if name == "none":
        return None, {}, None
    node = compose_option("denoiser", name)
    node.checkpoint = to_absolute_path(str(node.checkpoint))
    den = instantiate(node)
    if not hasattr(den, "operating_points"):
        raise ConfigError(
            f"finetune.denoiser={name}: not a D-Net (its operating points are chosen here); "
            "use dnet, dnet_full or none"
        )
    points = dict(den.operating_points) or {"threshold": float(den.threshold)}
    own = next((k for k, v in points.items() if v == den.threshold), None)
    den.threshold = math.inf  # keep every point: one network pass, cut per operating point
    return den, points, own


def _fmt(x: float) -> str:
    return "-" if x is None or not math.isfinite(x) else f"{x:.3f}"


def report(cfg: DictConfig, out_dir: Path, summary: dict) -> dict:
    """Steps 2-4 of the module docstring after training into ``out_dir``; returns what
    ``results.json`` holds."""
    ft = cfg.finetune
    data = instantiate(cfg.data, _convert_="all")
    seq = data.open()
    sensor = OmegaConf.to_container(cfg.sensor, resolve=True)
    tuned = out_dir / "lc_net.pt"
    export_weights(summary["best_ckpt"], tuned)
    kfs = keyframes_from_ground_truth(seq, min_distance=data.min_distance,
                                      max_keyframes=data.max_keyframes,
                                      local_map_frames=int(ft.local_map_frames),
                                      progress=bool(ft.progress))  # fmt: skip
    ids = np.array([k.frame_index for k in kfs])
    poses = np.stack([k.pose for k in kfs])
    times = np.array([k.time for k in kfs])
    split = data.split(poses, times)
    held = split.held_back
    gt = distance_ground_truth(ids, poses, times, data.pos_max_distance, data.revisit_gap_s,
                               data.min_travelled_m)  # fmt: skip
    scored = {}
    for label, ckpt in (("shipped", None), ("fine-tuned", str(tuned))):
        det = run_detector(loop_detector(cfg, sensor, ckpt), kfs, bool(ft.progress),
                           f"{label} LC-Net")  # fmt: skip
        scored[label] = held_back_metrics(det, gt, held)
    # verification on the fine-tuned LC-Net's held-back candidates, per denoiser operating point
    verifier = instantiate(compose_option("verification", str(ft.verification)))
    verifier = verifier.for_sensor(sensor)
    ranked = run_detector(loop_detector(cfg, sensor, str(tuned)), kfs, bool(ft.progress),
                          "candidates", k=int(ft.candidates_per_query)).ranked  # fmt: skip
    pairs = [(int(q), int(c), float(yaw)) for q in np.flatnonzero(held)
             for c, _, yaw in ranked[q]]  # fmt: skip
    n = int(ft.candidate_neighbors)
    needed = sorted({q for q, _, _ in pairs} | {k for _, c, _ in pairs
                     for k in range(c - n, c + n + 1) if 0 <= k < len(kfs)})  # fmt: skip
    raw = {k: np.asarray(kfs[k].cloud()) for k in needed}
    radius, max_false = float(data.pos_max_distance), int(ft.max_false)
    verification = {"none": thresholds_on(
        verified_candidates(kfs, raw, pairs, verifier, n, "verify", bool(ft.progress)),
        verifier, radius, max_false)}  # fmt: skip
    den, points, own = denoiser_options(cfg)
    if den is not None:
        cleaned = {k: den(raw[k]) for k in tqdm(needed, desc="D-Net", disable=not ft.progress,
                                                leave=False)}  # fmt: skip
        for name, thr in points.items():
            clouds = {k: r.points[r.score[r.kept] <= thr] for k, r in cleaned.items()}
            found = verified_candidates(kfs, clouds, pairs, verifier, n, f"verify {name}",
                                        bool(ft.progress))  # fmt: skip
            verification[name] = {**thresholds_on(found, verifier, radius, max_false),
                                   "threshold": thr}  # fmt: skip
    chosen_point, dnet_helps = None, None
    if points:

        def true_accepted(name: str) -> int:
            """True candidates through at the chosen thresholds (the configured ones where
            none could be chosen), -1 past the false-candidate bound."""
            v = verification[name]
            c = v["chosen"] or v["configured"]
            return c["true_accepted"] if c["false_accepted"] <= max_false else -1

        chosen_point = max(points, key=lambda k: (true_accepted(k), k == own))
        dnet_helps = true_accepted(chosen_point) >= true_accepted("none")
    result = {
        "recording": str(seq.path),
        "sensor": str(sensor.get("name")),
        "init_from": summary.get("init_from"),
        "fine_tuned": str(tuned),
        "training": {k: summary.get(k) for k in ("epochs", "monitor", "best", "time_s")},
        "split": {
            "keyframes": len(kfs),
            "train": int(split.train.sum()),
            "held_back": int(held.sum()),
            "left_out": int(split.excluded.sum()),
            "train_revisits": split.train_revisits,
            "held_back_revisits": split.held_back_revisits,
        },
        "loop": str(ft.loop),
        "loops": {label: {k: m[k] for k in LOOP_KEYS} for label, m in scored.items()},
        "verification_method": verifier.method,
        "verification": verification,
        "denoiser": None if den is None else str(ft.denoiser),
        "denoiser_operating_point": chosen_point,
        "denoiser_own_operating_point": own,
        # D-Net at its chosen point lets at least as many true candidates through as no
        # denoiser (None: no D-Net scored)
        "denoiser_keeps_loops": dnet_helps,
    }
    result["overrides"] = run_slam_overrides(result, tuned)
    (out_dir / "results.json").write_text(json.dumps(result, indent=1, default=float))
    (out_dir / "results.md").write_text(results_markdown(result))
    print_summary(result, out_dir)
    return result


def run_slam_overrides(result: dict, tuned: Path) -> dict[str, list[str]]:
    """run_slam overrides per denoiser choice: the fine-tuned LC-Net for every field of view
    and the thresholds chosen with that denoiser (the configured ones where none could be)."""
    loop = [f"loop={result['loop']}", f"loop.checkpoint={tuned}",
            f"loop.narrow_fov_checkpoint={tuned}"]  # fmt: skip
    out = {}
    for name, v in result["verification"].items():
        if name != "none" and name != result["denoiser_operating_point"]:
            continue
        pick = v["chosen"] or v["configured"]
        args = [*loop, f"verification={result['verification_method']}",
                f"verification.min_fitness={pick['min_fitness']}",
                f"verification.min_structure_fitness={pick['min_structure_fitness']}",
                "verification.sensor_thresholds=false"]  # fmt: skip
        if name == "none":
            out["denoiser=none"] = ["denoiser=none", *args]
        else:
            den = f"denoiser={result['denoiser']}"
            choice = (f"denoiser.operating_point={name}" if name != "threshold"
                      else f"denoiser.threshold={v['threshold']}")  # fmt: skip
            out[den] = [den, choice, *args]
    return out


def results_markdown(r: dict) -> str:
    """``results.md``: the split, the held-back loop figures side by side, the verification
    and D-Net choices, the overrides."""
    s = r["split"]
    lines = [
        f"# Fine-tuned LC-Net on {r['recording']}",
        "",
        f"Sensor `{r['sensor']}`; started from `{r['init_from']}`; "
        f"epochs: {r['training']['epochs']}, best validation AP {_fmt(r['training']['best'])} "
        "(held-back pairs); "
        f"written to `{r['fine_tuned']}`.",
        "",
        f"Split: {s['keyframes']} keyframes, {s['train']} train ({s['train_revisits']} "
        f"revisits), {s['held_back']} held back ({s['held_back_revisits']} revisits), "
        f"{s['left_out']} left out near the held-back ones.",
        "",
        "## Loops on the held-back part",
        "",
        "Every keyframe queried against all earlier ones; figures over the held-back queries.",
        "",
    ]
    rows = [[label, str(m["queries"]), str(m["loops"]), _fmt(m["f1_max"]),
             _fmt(m["recall_at_1"]), _fmt(m["f1_max_threshold"])]
            for label, m in r["loops"].items()]  # fmt: skip
    lines.append(markdown_table(["LC-Net", "queries", "loops", "F1max", "recall@1",
                                 "F1max threshold"], rows))  # fmt: skip
    ship, tune = r["loops"]["shipped"], r["loops"]["fine-tuned"]
    gain = tune["f1_max"] - ship["f1_max"]
    verdict = "helped" if gain > 0 else "did not help" if gain < 0 else "changed nothing"
    lines += [
        "",
        f"Fine-tuning {verdict} on the held-back part (F1max {_fmt(ship['f1_max'])} -> "
        f"{_fmt(tune['f1_max'])}, recall@1 {_fmt(ship['recall_at_1'])} -> "
        f"{_fmt(tune['recall_at_1'])}).",
        "",
        f"## Verification thresholds ({r['verification_method']})",
        "",
        "The fine-tuned LC-Net's best candidates of each held-back query, registered as the "
        "loop closer does; true: within the loop radius. The chosen thresholds admit the most "
        "true candidates with at most the allowed false ones, never below the configured ones.",
        "",
    ]
    rows = []
    for name, v in r["verification"].items():
        c, ch = v["configured"], v["chosen"]
        label = "no denoiser" if name == "none" else f"{r['denoiser']} {name}"
        chosen = ("- (needs true and false candidates)" if ch is None else
                  f"{ch['min_fitness']} / {ch['min_structure_fitness']}: "
                  f"{ch['true_accepted']} true, {ch['false_accepted']} false")  # fmt: skip
        configured = (f"{c['min_fitness']} / {c['min_structure_fitness']}: "
                      f"{c['true_accepted']} true, {c['false_accepted']} false")  # fmt: skip
        rows.append([label, f"{v['candidates']} ({v['true']} true)", configured, chosen])
    lines.append(markdown_table(["clouds", "candidates", "configured", "chosen"], rows))
    if r["denoiser_operating_point"]:
        lines += ["", f"D-Net operating point: `{r['denoiser_operating_point']}` (the checkpoint's "
                  f"own: `{r['denoiser_own_operating_point']}`)."]  # fmt: skip
        if not r["denoiser_keeps_loops"]:
            lines[-1] += (" At every operating point D-Net's cleaned clouds let fewer true "
                          "candidates through than the clouds as recorded: on this recording, "
                          "run loop closing without it (denoiser=none).")  # fmt: skip
    lines += ["", "## run_slam overrides", ""]
    for args in r["overrides"].values():
        lines += ["```", "python scripts/run_slam.py pipeline=full " + " ".join(args), "```"]
    return "\n".join(lines) + "\n"


def print_summary(r: dict, out_dir: Path) -> None:
    """A short summary on stdout: the held-back figures and the overrides."""
    ship, tune = r["loops"]["shipped"], r["loops"]["fine-tuned"]
    print(
        f"held-back part ({tune['queries']} queries, {tune['loops']} with a loop): "
        f"F1max {_fmt(ship['f1_max'])} shipped -> {_fmt(tune['f1_max'])} fine-tuned, "
        f"recall@1 {_fmt(ship['recall_at_1'])} -> {_fmt(tune['recall_at_1'])}"
    )
    for args in r["overrides"].values():
        print("run_slam overrides:", " ".join(args))
    print(f"results -> {out_dir / 'results.md'}")
