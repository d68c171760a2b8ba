"""Which process of a distributed training this is: torchrun's variables, else SLURM's.

``torchrun`` sets ``RANK``, ``WORLD_SIZE``, ``LOCAL_RANK``, ``MASTER_ADDR`` and ``MASTER_PORT``;
those win whenever ``RANK`` or ``WORLD_SIZE`` is set. Under SLURM (``srun``, or
``hydra/launcher=submitit_slurm``, which starts every task of a job through ``srun``) each task
has ``SLURM_PROCID`` (global rank), ``SLURM_NTASKS`` (world size) and ``SLURM_LOCALID`` (rank
on its node), so the tasks of one job form one process group:

- rendezvous host: ``MASTER_ADDR`` when set, else the first host of ``SLURM_STEP_NODELIST`` /
  ``SLURM_JOB_NODELIST`` (task 0 runs there), else ``SLURM_LAUNCH_NODE_IPADDR`` (the node that
  ran ``srun``: the login node for an ``srun`` started there, hence only the last resort);
- port: ``MASTER_PORT`` when set, else ``15000 + SLURM_JOB_ID % 10000`` (the same on every
  task of a job, different for jobs sharing a node), else torch's 29500.

Every task must be started as its own process (``srun`` or submitit): a lone ``python`` in an
``sbatch --ntasks=4`` script would wait for three peers that never come.
"""

from __future__ import annotations

import os
import re
from collections.abc import Mapping
from dataclasses import dataclass

import torch.distributed as dist

from dlc.errors import ConfigError

TORCH_DEFAULT_PORT = 29500
#: ports derived from SLURM_JOB_ID: BASE + job_id % SPAN (below Linux's ephemeral range)
SLURM_PORT_BASE, SLURM_PORT_SPAN = 15000, 10000


@dataclass(frozen=True)
class DistEnv:
    """The process's place in a training: ``world`` processes, this one ``rank`` (``local_rank``
    on its node), joining through ``init_method``; ``source`` is ``single``, ``torchrun`` or
    ``slurm``."""

    world: int
    rank: int
    local_rank: int
    init_method: str
    source: str


def first_host(nodelist: str) -> str:
    """First host of a SLURM host list, without calling ``scontrol``:
    ``node[01-04,07],gpu3`` -> ``node01``, ``rack[1-2]-n[3-4]`` -> ``rack1-n3``.

    Raises:
        ConfigError: an empty or unbalanced list.
    """
    depth, end = 0, len(nodelist)
    for i, ch in enumerate(nodelist):
        if ch == "[":
            depth += 1
        elif ch == "]":
            depth -= 1
        elif ch == "," and depth == 0:
            end = i
            break
    head = nodelist[:end].strip()
    host = re.sub(r"\[([^\[\]]*)\]", lambda m: m.group(1).split(",")[0].split("-")[0], head)
    if not host or "[" in host or "]" in host:
        raise ConfigError(f"SLURM node list {nodelist!r}: cannot read its first host")
    return host


def slurm_port(job_id: str | None) -> int:
    """The rendezvous port of a SLURM job (:data:`SLURM_PORT_BASE` + id % span; 29500 without
    a job id)."""
    if not job_id:
        return TORCH_DEFAULT_PORT
    if not job_id.isdigit():
        raise ConfigError(f"SLURM_JOB_ID={job_id!r} is not a number; set MASTER_PORT")
    return SLURM_PORT_BASE + int(job_id) % SLURM_PORT_SPAN


def _int(environ: Mapping[str, str], key: str, default: int) -> int:
    value = environ.get(key)
    if value is None or value == "":
        return default
    try:
        return int(value)
    except ValueError:
        raise ConfigError(f"environment variable {key}={value!r} is not an integer") from None


def _slurm_host(environ: Mapping[str, str]) -> str:
    if environ.get("MASTER_ADDR"):
        return environ["MASTER_ADDR"]
    nodelist = environ.get("SLURM_STEP_NODELIST") or environ.get("SLURM_JOB_NODELIST")
    if nodelist:
        return first_host(nodelist)
    if environ.get("SLURM_LAUNCH_NODE_IPADDR"):
        return environ["SLURM_LAUNCH_NODE_IPADDR"]
    raise ConfigError(
        "SLURM_NTASKS > 1 but neither MASTER_ADDR, SLURM_JOB_NODELIST nor "
        "SLURM_LAUNCH_NODE_IPADDR is set: cannot find the rendezvous host"
    )


def dist_env(environ: Mapping[str, str] | None = None) -> DistEnv:
    """This process's :class:`DistEnv` from ``environ`` (default ``os.environ``); see the
    module docstring for the precedence.

    Raises:
        ConfigError: a non-integer variable, a rank outside ``[0, world)``, or a SLURM job of
            several tasks without a rendezvous host.
    """
    env = os.environ if environ is None else environ
    if "RANK" in env or "WORLD_SIZE" in env:
        world, rank = _int(env, "WORLD_SIZE", 1), _int(env, "RANK", 0)
        local, method, source = _int(env, "LOCAL_RANK", 0), "env://", "torchrun"
    elif "SLURM_PROCID" in env and "SLURM_NTASKS" in env:
        world, rank = _int(env, "SLURM_NTASKS", 1), _int(env, "SLURM_PROCID", 0)
        local, source = _int(env, "SLURM_LOCALID", 0), "slurm"
        method = ""
        if world > 1:
            port = _int(env, "MASTER_PORT", slurm_port(env.get("SLURM_JOB_ID")))
            method = f"tcp://{_slurm_host(env)}:{port}"
    else:
        return DistEnv(1, 0, 0, "", "single")
    if not 0 <= rank < world:
        raise ConfigError(f"{source}: rank {rank} outside a world of {world} processes")
    return DistEnv(world, rank, local, method, source)


def init_process_group(env: DistEnv, backend: str) -> None:
    """Join the process group of ``env`` (``gloo`` or ``nccl``) unless already joined."""
    if not dist.is_initialized():
        dist.init_process_group(
            backend=backend, init_method=env.init_method, world_size=env.world, rank=env.rank
        )
