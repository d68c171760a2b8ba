"""Run integrity: every reproduction as a row, run as a user would run it.

Each row of :data:`CASES` runs ``scripts/run_slam.py`` on a tiny generated sequence (24 frames,
``pipeline=odometry``) and asserts the exit code, the one ``error:`` line and what is left in
the run folder. The cases that need two processes, a signal or a launcher have their own
tables below: concurrent runs, SIGINT / SIGTERM during a D-Net run, four runs at once through
the joblib launcher, and the rule by which ``make_tables`` reuses a run.
"""

from __future__ import annotations

import csv
import fcntl
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from slam_fixtures import FRAMES, copy_sequence, scan_path, tiny_synthetic, write_points

from dlc.eval.paper_tables import finished
from dlc.io.kitti import read_pose_matrix_file

REPO = Path(__file__).resolve().parents[1]
HOST = socket.gethostname()
FAST = ["progress=false", "plots=false", "odometry.deskew=false", "odometry.max_num_threads=1"]
ODOMETRY = ["dataset=synthetic", "pipeline=odometry", *FAST]
ENV = {**os.environ, "OMP_NUM_THREADS": "1", "MPLBACKEND": "Agg"}
ENV.pop("DLC_DEBUG", None)
#: metrics.json keys that measure time (differ between two runs of the same input)
TIMING_KEYS = {"ms_per_frame_median", "ms_per_frame_mean", "hz"}

# A run_slam.py whose streamed files fail like a full disk or a denied folder:
# argv: the run file's name, the writes that succeed (-1: opening fails), an errno name, then
# run_slam.py and its overrides
FAULTY = """
import errno, os, runpy, sys
import dlc.slam.outputs as outputs
name, good, code = sys.argv[1], int(sys.argv[2]), getattr(errno, sys.argv[3])
real = outputs.open_stream

class Failing:
    def __init__(self, f):
        self.f, self.writes = f, 0
    def write(self, data):
        self.writes += 1
        if self.writes > good:
            self.f.write(data[: len(data) // 2])  # half a line reaches the disk, then it is full
            raise OSError(code, os.strerror(code))
        return self.f.write(data)
    def __getattr__(self, attr):
        return getattr(self.f, attr)

def open_stream(path):
    if path.name == name and good < 0:
        raise PermissionError(code, os.strerror(code), str(path))
    return Failing(real(path)) if path.name == name else real(path)

outputs.open_stream = open_stream
sys.argv = sys.argv[4:]
runpy.run_path(sys.argv[0], run_name="__main__")
"""


@pytest.fixture(scope="module")
def root(tmp_path_factory) -> Path:
    return tiny_synthetic(tmp_path_factory.getbasetemp())


def run_slam(*overrides: str, faulty: list[str] | None = None, timeout: float = 120):
    """``scripts/run_slam.py`` in a subprocess (through :data:`FAULTY` when ``faulty``)."""
    cmd = [sys.executable, str(REPO / "scripts" / "run_slam.py"), *overrides]
    if faulty is not None:
        cmd[1:1] = ["-c", FAULTY, *faulty]
    return subprocess.run(cmd, capture_output=True, text=True, env=ENV, cwd=REPO,
                          timeout=timeout)  # fmt: skip


def error_lines(stderr: str) -> list[str]:
    return [line for line in stderr.splitlines() if line.startswith("error:")]


def metrics(out: Path) -> dict:
    return json.loads((out / "metrics.json").read_text())


def pose_rows(out: Path) -> int:
    """Rows of poses_kitti.txt; every one must parse as 12 numbers."""
    path = out / "poses_kitti.txt"
    if not path.read_text():
        return 0
    return len(read_pose_matrix_file(path))


def csv_rows(path: Path) -> list[list[str]]:
    """The rows of a CSV below its header; each must have the header's column count."""
    with open(path, newline="") as f:
        header, *rows = list(csv.reader(f))
    assert all(len(r) == len(header) for r in rows), path
    return rows


def dead_pid() -> int:
    """The pid of a process that has ended."""
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def earlier_run(out: Path, status: str, poses: int, *extra: str) -> dict[str, bytes]:
    """What an earlier run (or a killed one) left in ``out``; returns the files' bytes."""
    out.mkdir(parents=True)
    (out / "metrics.json").write_text(json.dumps({"status": status, "frames_done": poses}))
    (out / "poses_kitti.txt").write_text("1 0 0 0 0 1 0 0 0 0 1 0\n" * poses)
    for name in extra:
        (out / name).write_text(f"earlier {name}\n")
    return {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}


def unreadable(data: Path, frames) -> None:
    for i in frames:
        bad = scan_path(data, i)
        bad.write_bytes(bad.read_bytes()[:-6])


def repeat_scan(data: Path, source: int, target: int) -> None:
    """Frame ``target`` becomes a copy of frame ``source`` (scan, labels, point times)."""
    seq = data / "sequences" / "00"
    for folder, suffix in (("velodyne", "bin"), ("labels", "label"), ("timestamps", "bin")):
        shutil.copyfile(
            seq / folder / f"{source:06d}.{suffix}", seq / folder / f"{target:06d}.{suffix}"
        )


# -- the run_slam table -------------------------------------------------------------------------
@dataclass
class Case:
    """One reproduction: ``setup(tmp, root) -> (out_dir, extra overrides, context)`` prepares
    the folder / data; the run must exit with ``code`` and, when ``message`` is set, print
    exactly one ``error:`` line matching it; ``left(out, context, stderr)`` checks the disk."""

    name: str
    setup: Callable
    code: int
    message: str | None
    left: Callable
    faulty: list[str] | None = None


def fresh(tmp, root):
    return tmp / "run", [f"dataset.root={root}"], None


def left_ok(out, ctx, stderr):
    m = metrics(out)
    assert m["status"] == "ok" and m["frames_done"] == FRAMES == pose_rows(out)
    assert not (out / "run.lock").exists() and (out / ".hydra" / "config.yaml").is_file()


def finished_earlier(tmp, root):
    out = tmp / "run"
    files = earlier_run(out, "ok", FRAMES)
    (out / ".hydra").mkdir()
    (out / ".hydra" / "config.yaml").write_text("earlier: run\n")  # the earlier run's config
    return out, [f"dataset.root={root}"], files


def left_untouched(out, ctx, stderr):
    after = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    assert after == ctx  # refused before Hydra started: the earlier run's files as they were,
    assert (out / ".hydra" / "config.yaml").read_text() == "earlier: run\n"  # its config too
    assert not (out / "run.lock").exists()


def full_run_earlier(tmp, root):
    """An earlier pipeline=full run's files and a file of the user's in the folder."""
    out = tmp / "run"
    files = earlier_run(out, "ok", 60, "loops.csv", "map.ply", "keyframe_timing.csv",
                        "trajectory.png", "error_vs_distance.png", "notes.txt")  # fmt: skip
    return out, [f"dataset.root={root}", "overwrite=true"], files


def left_only_new_run(out, ctx, stderr):
    left_ok(out, ctx, stderr)
    for name in ("loops.csv", "map.ply", "keyframe_timing.csv", "error_vs_distance.png"):
        assert not (out / name).exists(), name
    assert (out / "notes.txt").read_bytes() == ctx["notes.txt"]  # not a run's file: kept


def killed_earlier(tmp, root, overwrite=True):
    """What kill -9 leaves: status running, 10 of 24 poses, the lock of a dead process."""
    out = tmp / "run"
    earlier_run(out, "running", 10)
    pid = dead_pid()
    (out / "run.lock").write_text(f"{pid} {HOST}\n")
    return out, [f"dataset.root={root}"] + (["overwrite=true"] if overwrite else []), pid


def left_replaced_stale_lock(out, pid, stderr):
    left_ok(out, pid, stderr)
    assert stderr.count(f"replacing the stale lock of pid {pid} on {HOST}") == 1


def left_killed_run_as_is(out, pid, stderr):
    assert metrics(out)["status"] == "running" and pose_rows(out) == 10  # as the kill left it
    assert not finished(out, FRAMES)  # make_tables does not take it for a finished run
    # refused before anything ran: the folder as the kill left it, stale lock included (the
    # next run with overwrite=true replaces it: killed-run-stale-lock-replaced)
    assert (out / "run.lock").read_text() == f"{pid} {HOST}\n"


def lock_of_live_process(tmp, root):
    """run.lock naming a process that runs on this host (it holds no flock)."""
    out = tmp / "run"
    out.mkdir()
    sleeper = subprocess.Popen(["sleep", "60"])
    (out / "run.lock").write_text(f"{sleeper.pid} {HOST}\n")
    return out, [f"dataset.root={root}"], sleeper


def left_lock_only(out, ctx, stderr):
    assert sorted(p.name for p in out.iterdir()) == [".hydra", "run.lock", "run_slam.log"]
    if isinstance(ctx, subprocess.Popen):
        ctx.kill()
        ctx.wait()


def lock_held(tmp, root):
    """Another process holds run.lock's flock (its recorded pid says nothing)."""
    out = tmp / "run"
    out.mkdir()
    (out / "run.lock").write_text(f"{dead_pid()} {HOST}\n")
    fd = os.open(out / "run.lock", os.O_RDWR)
    fcntl.flock(fd, fcntl.LOCK_EX)
    return out, [f"dataset.root={root}"], fd


def left_lock_held(out, fd, stderr):
    left_lock_only(out, fd, stderr)
    os.close(fd)


def damaged(frames, *overrides):
    def setup(tmp, root):
        data = copy_sequence(root, tmp / "data")
        unreadable(data, frames)
        return tmp / "run", [f"dataset.root={data}", "dataset.skip_bad_frames=true",
                             *overrides], None  # fmt: skip

    return setup


def left_failed(frames_done, error):
    def left(out, ctx, stderr):
        m = metrics(out)
        assert m["status"] == "failed" and re.search(error, m["error"])
        assert m["frames_done"] == frames_done == pose_rows(out)
        assert not (out / "run.lock").exists()

    return left


def left_skipped(out, ctx, stderr):
    left_ok(out, ctx, stderr)
    assert metrics(out)["skipped_frame_indices"] == [7, 16]


def left_nothing(out, ctx, stderr):
    assert not (out / "metrics.json").exists() and not (out / "poses_kitti.txt").exists()


def suspicious_scans(tmp, root):
    data = copy_sequence(root, tmp / "data")
    for i in (5, 15):
        write_points(data, i, np.zeros((5000, 4), np.float32))
    for i in range(10, 14):
        repeat_scan(data, 9, i)
    return tmp / "run", [f"dataset.root={data}"], None


def left_counted(out, ctx, stderr):
    left_ok(out, ctx, stderr)
    m = metrics(out)
    assert (m["zero_frames"], m["zero_frame_indices"]) == (2, [5, 15])
    assert m["degenerate_frames"] == 2  # not registered: the pose coasts over them
    assert (m["repeated_frames"], m["repeated_frame_indices"]) == (4, [10, 11, 12, 13])
    warned = [line for line in stderr.splitlines() if "UserWarning" in line]
    assert len(warned) == 2  # one line per kind, not one per frame
    assert "4 scan(s) repeat the scan before them exactly: frames 10, 11, 12, 13" in warned[1]
    assert "2 scan(s) are all zeros (every point at the sensor origin): frames 5, 15" in warned[0]


def left_whole_timing_rows(out, ctx, stderr):
    left_failed(6, r"timing\.csv: cannot write")(out, ctx, stderr)
    assert [int(r[0]) for r in csv_rows(out / "timing.csv")] == list(range(5))


def unpadded_names(tmp, root):
    """Scan names 0.bin .. N.bin (labels and point times alike): read in natural order."""
    data = copy_sequence(root, tmp / "data")
    seq = data / "sequences" / "00"
    for folder in ("velodyne", "labels", "timestamps", "clean"):
        for f in sorted((seq / folder).glob("*")) if (seq / folder).is_dir() else []:
            f.rename(f.with_name(f"{int(f.stem)}{f.suffix}"))
    return tmp / "run", [f"dataset.root={data}"], fresh(tmp, root)


def left_same_poses_as_padded(out, ctx, stderr):
    left_ok(out, ctx, stderr)
    assert "not zero-padded" in stderr
    reference = out.parent / "padded"  # the same scans with zero-padded names
    proc = run_slam(*ODOMETRY, f"out_dir={reference}", *ctx[1])
    assert proc.returncode == 0, proc.stderr[-2000:]
    np.testing.assert_allclose(
        read_pose_matrix_file(out / "poses_kitti.txt"),
        read_pose_matrix_file(reference / "poses_kitti.txt"), atol=1e-6,
    )  # fmt: skip


def scaled_rotation_in_ground_truth(tmp, root):
    data = copy_sequence(root, tmp / "data")
    path = data / "poses" / "00.txt"
    lines = path.read_text().splitlines()
    values = np.array(lines[3].split(), float).reshape(3, 4)
    values[:, :3] *= 1.5  # not a rotation any more
    lines[3] = " ".join(f"{v:.9e}" for v in values.ravel())
    path.write_text("\n".join(lines) + "\n")
    return tmp / "run", [f"dataset.root={data}"], None


def under_a_file(tmp, root):
    (tmp / "file").write_text("not a folder\n")
    return tmp / "file" / "run", [f"dataset.root={root}"], None


def left_file_alone(out, ctx, stderr):
    assert out.parent.read_text() == "not a folder\n"


def read_only_folder(tmp, root):
    """An empty out_dir without write permission (root writes there anyway: skipped; the
    permission-denied row covers a denied file for root too)."""
    if os.geteuid() == 0:
        pytest.skip("root may write into a read-only folder")
    out = tmp / "run"
    out.mkdir(mode=0o555)
    return out, [f"dataset.root={root}"], None


def left_empty(out, ctx, stderr):
    assert list(out.iterdir()) == []


CASES = [
    Case("fresh-run-ok", fresh, 0, None, left_ok),
    Case("rerun-into-finished-run-refused", finished_earlier, 2,
         r"error: \S+/run: is not empty \(metrics\.json, poses_kitti\.txt\); pass overwrite=true"
         r" to replace the earlier run's files, or choose another out_dir \(SLAM runs cannot be"
         r" resumed\)", left_untouched),
    Case("overwrite-removes-earlier-run-files", full_run_earlier, 0, None, left_only_new_run),
    Case("killed-run-not-reused", lambda t, r: killed_earlier(t, r, overwrite=False), 2,
         r"error: \S+/run: is not empty \(metrics\.json, poses_kitti\.txt\); pass overwrite=true",
         left_killed_run_as_is),
    Case("killed-run-stale-lock-replaced", killed_earlier, 0, None, left_replaced_stale_lock),
    Case("lock-of-live-process", lock_of_live_process, 2,
         rf"error: \S+/run: another run \(pid \d+ on {HOST}\) is writing into this folder; wait"
         rf" for it to end or choose another out_dir \(if none runs, delete \S+/run\.lock\)",
         left_lock_only),
    Case("lock-held-by-another-process", lock_held, 2,
         r"error: \S+/run: another run \(pid \d+ on \S+\) is writing into this folder",
         left_lock_held),
    Case("every-scan-unreadable-skipped", damaged(range(FRAMES)), 2,
         r"error: \S+/sequences/00: 2 of its 24 frames could not be read by frame 1, more than"
         r" dataset\.max_bad_frames=0\.05 of them; the first: \S+/000000\.bin: file size .*;"
         r" repair those scans or raise dataset\.max_bad_frames",
         left_failed(0, r"2 of its 24 frames could not be read")),
    Case("bad-frames-past-max_bad_frames", damaged([7, 16]), 2,
         r"error: \S+/sequences/00: 2 of its 24 frames could not be read by frame 16, more"
         r" than dataset\.max_bad_frames=0\.05",
         left_failed(16, r"by frame 16")),
    Case("bad-frames-within-max_bad_frames", damaged([7, 16], "dataset.max_bad_frames=0.1"), 0,
         None, left_skipped),
    Case("max_bad_frames-not-a-fraction", damaged([7], "dataset.max_bad_frames=1.5"), 2,
         r"error: dataset\.max_bad_frames=1\.5: use a fraction of the frames from 0 to 1",
         left_nothing),
    Case("repeated-and-all-zero-scans-counted", suspicious_scans, 0, None, left_counted),
    Case("disk-full-on-poses", fresh, 2,
         r"error: \S+/run/poses_kitti\.txt: cannot write \(No space left on device\); free disk"
         r" space or choose an out_dir on another disk",
         left_failed(10, r"poses_kitti\.txt: cannot write"),
         faulty=["poses_kitti.txt", "10", "ENOSPC"]),
    Case("disk-full-on-timing", fresh, 2,
         r"error: \S+/run/timing\.csv: cannot write \(No space left on device\)",
         left_whole_timing_rows, faulty=["timing.csv", "6", "ENOSPC"]),
    Case("permission-denied", fresh, 2,
         r"error: \S+/run/keyframes\.txt: cannot write \(Permission denied\); make the folder"
         r" writable or choose another out_dir",
         left_failed(0, r"keyframes\.txt: cannot write"),
         faulty=["keyframes.txt", "-1", "EACCES"]),
    Case("unpadded-scan-names-natural-order", unpadded_names, 0, None,
         left_same_poses_as_padded),
    Case("ground-truth-rotation-not-rigid", scaled_rotation_in_ground_truth, 2,
         r"error: \S+/poses/00\.txt: line 4: the rotation block is not a rotation", left_nothing),
    Case("out_dir-under-a-file", under_a_file, 2, r"error: out_dir=\S+/file/run: \S+/file is a"
         r" file, not a folder", left_file_alone),
    Case("out_dir-read-only", read_only_folder, 2, r"error: out_dir=\S+/run: cannot write in"
         r" \S+/run \(Permission denied\)", left_empty),
]  # fmt: skip


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_run_slam_case(case: Case, root, tmp_path):
    out, overrides, ctx = case.setup(tmp_path, root)
    proc = run_slam(*ODOMETRY, f"out_dir={out}", *overrides, faulty=case.faulty)
    assert proc.returncode == case.code, proc.stderr[-3000:]
    assert "Traceback" not in proc.stderr, proc.stderr[-3000:]
    errors = error_lines(proc.stderr)
    if case.message is None:
        assert errors == []
    else:
        assert len(errors) == 1 and re.match(case.message, errors[0]), proc.stderr[-3000:]
    case.left(out, ctx, proc.stderr)


# -- two processes on one folder ------------------------------------------------------------------
def test_two_runs_into_one_folder_at_once(root, tmp_path):
    """Started together: one run owns the folder, the other stops with one line (the lock,
    or the finished run it finds); the folder holds one whole run."""
    out = tmp_path / "run"
    cmd = [sys.executable, str(REPO / "scripts" / "run_slam.py"), *ODOMETRY,
           f"dataset.root={root}", f"out_dir={out}"]  # fmt: skip
    procs = [subprocess.Popen(cmd, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True,
                              env=ENV, cwd=REPO) for _ in range(2)]  # fmt: skip
    results = sorted((p.wait(timeout=120), p.stderr.read()) for p in procs)
    (ok_code, ok_err), (refused_code, refused_err) = results
    assert (ok_code, error_lines(ok_err)) == (0, [])
    assert refused_code == 2 and len(error_lines(refused_err)) == 1
    # the owner writes its pid just after taking the lock: a run refused in between names
    # "another process"
    owner = rf"(pid \d+ on {HOST}|another process)"
    assert re.match(rf"error: {out}: (another run \({owner}\) is writing into this"
                    r" folder|is not empty)", error_lines(refused_err)[0])  # fmt: skip
    left_ok(out, None, ok_err)
    assert len(csv_rows(out / "timing.csv")) == FRAMES


# -- signals --------------------------------------------------------------------------------------
def default_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


# (signal, exit status, status left in metrics.json, one line printed); kill -9 cannot be
# handled: the folder says "running" and keeps its lock, which the next run finds stale
SIGNAL_CASES = [
    ("SIGINT", 130, "interrupted", True),
    ("SIGTERM", 143, "interrupted", True),
    ("SIGKILL", -9, "running", False),
]


@pytest.mark.parametrize(("name", "code", "status", "said"), SIGNAL_CASES,
                         ids=[c[0] for c in SIGNAL_CASES])  # fmt: skip
def test_signal_during_a_dnet_run(name, code, status, said, root, tmp_path):
    """pipeline=full denoiser=dnet stopped after its first frames: the keyframe worker is
    joined (no abort), the status says how the run ended, the poses so far parse."""
    out = tmp_path / "run"
    cmd = [sys.executable, str(REPO / "scripts" / "run_slam.py"), "dataset=synthetic",
           f"dataset.root={root}", *FAST, "pipeline=full", "denoiser=dnet",
           f"denoiser.checkpoint={REPO / 'checkpoints' / 'denoise_net.pt'}",
           f"out_dir={out}"]  # fmt: skip
    # SIGINT as from a terminal (a background shell would start the child ignoring it)
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            env=ENV, cwd=REPO, preexec_fn=default_sigint)  # fmt: skip
    poses = out / "poses_kitti.txt"
    deadline = time.monotonic() + 90
    # by frame 8 the worker is inside D-Net with keyframes queued (where the abort was)
    while not (poses.is_file() and poses.read_text().count("\n") >= 8):
        assert proc.poll() is None and time.monotonic() < deadline, proc.stderr.read()
        time.sleep(0.02)
    assert metrics(out)["status"] == "running"  # from the start, not only at the end
    proc.send_signal(getattr(signal, name))
    assert proc.wait(timeout=60) == code
    stderr = proc.stderr.read()
    assert "terminate called" not in stderr and "Traceback" not in stderr, stderr
    m = metrics(out)
    assert m["status"] == status and pose_rows(out) >= 8
    csv_rows(out / "keyframe_timing.csv")  # whole rows only
    assert not (out / "map.ply").exists() and not finished(out, FRAMES)
    if said:
        assert m["frames_done"] == pose_rows(out) <= FRAMES
        assert stderr.strip().splitlines()[-1] == (
            f"interrupted: {out}: stopped by {name} after {m['frames_done']} frames; their"
            " poses are kept, metrics.json says status interrupted"
        )
        assert not (out / "run.lock").exists()
    else:
        assert (out / "run.lock").read_text() == f"{proc.pid} {HOST}\n"


# -- load: four runs at once ----------------------------------------------------------------------
def part_of(root: Path, dest: Path, name: str, start: int, count: int) -> None:
    """Frames ``start .. start + count - 1`` of sequence 00 as sequence ``name`` of ``dest``."""
    src, seq = root / "sequences" / "00", dest / "sequences" / name
    (seq / "velodyne").mkdir(parents=True)
    (dest / "poses").mkdir(exist_ok=True)
    for j, i in enumerate(range(start, start + count)):
        shutil.copyfile(src / "velodyne" / f"{i:06d}.bin", seq / "velodyne" / f"{j:06d}.bin")
    shutil.copyfile(src / "calib.txt", seq / "calib.txt")
    lines = (src / "times.txt").read_text().splitlines()[start : start + count]
    (seq / "times.txt").write_text("\n".join(lines) + "\n")
    lines = (root / "poses" / "00.txt").read_text().splitlines()[start : start + count]
    (dest / "poses" / f"{name}.txt").write_text("\n".join(lines) + "\n")


def test_four_runs_at_once_match_four_in_a_row(root, tmp_path):
    """``-m hydra/launcher=joblib`` over four ~20-frame sequences (four processes at once)
    gives the metrics of the same sweep run one after another (timing aside)."""
    data = tmp_path / "data"
    for k in range(4):
        part_of(root, data, f"{k:02d}", k, FRAMES - 4)
    sweep = [*ODOMETRY, f"dataset.root={data}", "dataset.sequence=00,01,02,03"]

    def sweep_metrics(kind: str, *launcher: str) -> dict:
        runs = tmp_path / kind
        proc = run_slam("-m", *launcher, *sweep, f"out_dir={runs}/${{dataset.sequence}}",
                        f"hydra.sweep.dir={tmp_path / 'sweeps' / kind}", timeout=180)  # fmt: skip
        assert proc.returncode == 0, proc.stderr[-3000:]
        found = {}
        for k in range(4):
            m = metrics(runs / f"{k:02d}")
            assert m["status"] == "ok" and m["frames_done"] == FRAMES - 4
            found[k] = {key: v for key, v in m.items() if key not in TIMING_KEYS}
        return found

    parallel = sweep_metrics("parallel", "hydra/launcher=joblib", "hydra.launcher.n_jobs=4")
    serial = sweep_metrics("serial")
    assert parallel == serial
    assert len({m["ate_rmse_m"] for m in serial.values()}) == 4  # four different runs


# -- make_tables: which run folders count as finished ---------------------------------------------
REUSE = [
    ("ok-and-every-pose", "ok", FRAMES, True),
    ("ok-but-poses-cut", "ok", 10, False),  # a killed rerun over a finished run's metrics
    ("running", "running", FRAMES, False),
    ("failed", "failed", FRAMES, False),
    ("interrupted", "interrupted", 10, False),
    ("no-metrics", None, FRAMES, False),
]


@pytest.mark.parametrize(("status", "poses", "reused"), [r[1:] for r in REUSE],
                         ids=[r[0] for r in REUSE])  # fmt: skip
def test_make_tables_reuses_only_whole_ok_runs(status, poses, reused, tmp_path):
    out = tmp_path / "run"
    earlier_run(out, status or "ok", poses)
    if status is None:
        (out / "metrics.json").unlink()
    assert finished(out, FRAMES) is reused


# -- a real full device ---------------------------------------------------------------------------
@pytest.mark.skipif(not Path("/dev/full").exists(), reason="needs /dev/full (Linux)")
def test_line_file_on_a_full_device():
    """Writing to /dev/full (every write fails with ENOSPC) is the DataError naming it."""
    from dlc.errors import DataError
    from dlc.slam.outputs import LineFile

    with pytest.raises(DataError, match=r"^/dev/full: cannot write \(No space left on device\)"):
        LineFile("/dev/full").write("1 0 0 0 0 1 0 0 0 0 1 0\n")
