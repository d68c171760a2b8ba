"""Where and in which precision the networks run, decided at run time from what the machine has.

- ``device``: ``auto`` -> ``cuda`` when torch sees a GPU, else ``cpu``; ``cpu`` / ``cuda`` as
  given (``cuda`` without a GPU is refused with one line).
- ``precision``: ``auto`` -> ``bf16`` where the hardware computes bf16 natively (a CUDA GPU
  with bf16 support; a CPU with AVX512-BF16 or AMX-BF16, read from the CPU's flags), else
  ``fp32``. bf16 on a CPU without those instructions is emulated and slower than fp32.
"""

from __future__ import annotations

import functools
from pathlib import Path

import torch

from dlc.errors import ConfigError

DEVICES = ("auto", "cpu", "cuda")
PRECISIONS = ("auto", "fp32", "bf16")
#: CPU flags (``/proc/cpuinfo``) that mean native bf16 arithmetic
BF16_CPU_FLAGS = ("avx512_bf16", "amx_bf16")


#: flag prefixes of the vector instruction sets a benchmark reports (x86 and Arm)
VECTOR_ISA_PREFIXES = ("sse4", "avx", "fma", "amx", "asimd", "sve")


def _cpuinfo_field(keys: tuple[str, ...]) -> str | None:
    """The value of the first ``/proc/cpuinfo`` line starting with one of ``keys``."""
    info = Path("/proc/cpuinfo")
    if not info.is_file():
        return None
    for line in info.read_text(errors="replace").splitlines():
        if line.startswith(keys):
            return line.split(":", 1)[1].strip()
    return None


@functools.cache
def cpu_flags() -> frozenset[str]:
    """The instruction-set flags of this CPU (``/proc/cpuinfo``; empty where it is absent)."""
    return frozenset((_cpuinfo_field(("flags", "Features")) or "").split())


def cpu_model() -> str:
    """This CPU's model name (``/proc/cpuinfo``; empty where it is absent)."""
    return _cpuinfo_field(("model name",)) or ""


def vector_isa() -> list[str]:
    """The vector instruction sets among this CPU's flags (SSE4, AVX*, FMA, AMX, NEON, SVE),
    sorted: what a benchmark's speed depends on, detected at run time."""
    return sorted(f for f in cpu_flags() if f.startswith(VECTOR_ISA_PREFIXES))


def native_bf16(device: torch.device) -> bool:
    """Whether ``device`` computes bf16 in hardware."""
    if device.type == "cuda":
        return bool(torch.cuda.is_bf16_supported())
    return any(f in cpu_flags() for f in BF16_CPU_FLAGS)


def resolve_device(name: str) -> torch.device:
    """``auto`` | ``cpu`` | ``cuda`` (see the module docstring)."""
    if name not in DEVICES:
        raise ConfigError(f"device={name!r}: use one of {', '.join(DEVICES)}")
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name == "cuda" and not torch.cuda.is_available():
        raise ConfigError("device=cuda, but torch sees no GPU: use device=auto or device=cpu")
    return torch.device(name)


def resolve_precision(name: str, device: torch.device) -> torch.dtype:
    """``auto`` | ``fp32`` | ``bf16`` -> the compute dtype (see the module docstring)."""
    if name not in PRECISIONS:
        raise ConfigError(f"precision={name!r}: use one of {', '.join(PRECISIONS)}")
    if name == "auto":
        return torch.bfloat16 if native_bf16(device) else torch.float32
    return torch.bfloat16 if name == "bf16" else torch.float32
