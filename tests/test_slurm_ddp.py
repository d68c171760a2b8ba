"""DDP under SLURM: the tasks of one job (SLURM_PROCID / SLURM_NTASKS / SLURM_LOCALID and the
node list) form one process group; torchrun's variables win; the node-list parser."""

import os
import socket
import subprocess
import sys
import textwrap

import pytest

from dlc.errors import ConfigError
from dlc.train.distributed import DistEnv, dist_env, first_host, slurm_port


@pytest.mark.parametrize(
    ("nodelist", "host"),
    [
        ("localhost", "localhost"),
        ("node[01-04]", "node01"),
        ("node[07,01-03]", "node07"),
        ("gpu-a[009-012],gpu-b3", "gpu-a009"),
        ("login1,node[1-2]", "login1"),
        ("rack[1-2]-n[3-4]", "rack1-n3"),
        (" c12 ", "c12"),
    ],
)
def test_first_host_of_a_slurm_node_list(nodelist, host):
    assert first_host(nodelist) == host


@pytest.mark.parametrize("bad", ["", "node[01-04", "]x"])
def test_first_host_refuses_broken_lists(bad):
    with pytest.raises(ConfigError, match="node list"):
        first_host(bad)


SLURM = {"SLURM_PROCID": "3", "SLURM_NTASKS": "4", "SLURM_LOCALID": "1",
         "SLURM_JOB_NODELIST": "node[12-13]", "SLURM_JOB_ID": "4242137",
         "SLURM_LAUNCH_NODE_IPADDR": "10.0.0.9"}  # fmt: skip


def test_slurm_variables_give_one_group():
    env = dist_env(SLURM)
    assert env == DistEnv(4, 3, 1, f"tcp://node12:{15000 + 2137}", "slurm")
    assert slurm_port("4242137") == 17137 and slurm_port(None) == 29500
    # MASTER_ADDR / MASTER_PORT win; the step's node list before the job's; launch IP last
    assert dist_env({**SLURM, "MASTER_ADDR": "h", "MASTER_PORT": "1234"}).init_method == (
        "tcp://h:1234"
    )
    step = {**SLURM, "SLURM_STEP_NODELIST": "node13"}
    assert dist_env(step).init_method.startswith("tcp://node13:")
    no_list = {k: v for k, v in SLURM.items() if k != "SLURM_JOB_NODELIST"}
    assert dist_env(no_list).init_method.startswith("tcp://10.0.0.9:")


def test_torchrun_wins_and_single_process_defaults():
    torchrun = {**SLURM, "RANK": "1", "WORLD_SIZE": "2", "LOCAL_RANK": "1"}
    assert dist_env(torchrun) == DistEnv(2, 1, 1, "env://", "torchrun")
    assert dist_env({}) == DistEnv(1, 0, 0, "", "single")
    one_task = {"SLURM_PROCID": "0", "SLURM_NTASKS": "1", "SLURM_JOB_ID": "7"}
    assert dist_env(one_task).world == 1  # a one-task job trains alone, no rendezvous
    with pytest.raises(ConfigError, match="rank 4 outside a world of 4"):
        dist_env({**SLURM, "SLURM_PROCID": "4"})
    with pytest.raises(ConfigError, match="SLURM_NTASKS='x'"):
        dist_env({**SLURM, "SLURM_NTASKS": "x"})
    with pytest.raises(ConfigError, match="rendezvous host"):
        dist_env({"SLURM_PROCID": "0", "SLURM_NTASKS": "2"})


# each task joins through the Trainer's code path and all-reduces its rank + 1
TASK = textwrap.dedent(
    """
    import torch, torch.distributed as dist
    from dlc.train.distributed import dist_env, init_process_group
    env = dist_env()
    init_process_group(env, backend="gloo")
    t = torch.tensor([env.rank + 1.0])
    dist.all_reduce(t)
    print(env.source, dist.get_world_size(), dist.get_rank(), env.local_rank, int(t.item()))
    dist.destroy_process_group()
    """
)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_two_slurm_tasks_form_one_process_group():
    ours = ("SLURM_", "RANK", "WORLD_SIZE", "LOCAL_RANK", "MASTER_")
    base = {k: v for k, v in os.environ.items() if not k.startswith(ours)}
    common = {**base, "OMP_NUM_THREADS": "1", "SLURM_NTASKS": "2", "SLURM_JOB_ID": "99",
              "SLURM_JOB_NODELIST": "127.0.0.1", "MASTER_PORT": str(_free_port())}  # fmt: skip
    procs = [
        subprocess.Popen([sys.executable, "-c", TASK], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True,
                         env={**common, "SLURM_PROCID": str(r), "SLURM_LOCALID": str(r)})
        for r in (0, 1)
    ]  # fmt: skip
    outs = [p.communicate(timeout=120) for p in procs]
    for p, (_, err) in zip(procs, outs, strict=True):
        assert p.returncode == 0, err[-3000:]
    lines = sorted(out.split() for out, _ in outs)
    assert lines == [["slurm", "2", "0", "0", "3"], ["slurm", "2", "1", "1", "3"]]
