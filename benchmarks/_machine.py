"""Which CPU a benchmark ran on, for the ``"cpu"`` key of every benchmark JSON.

A timing means something only next to the machine that produced it: the same code
runs 3-4x faster or slower from one CPU to another (clock, microarchitecture, the
SIMD width numpy and numba dispatch to), and a shared machine's load changes it
again. ``platform.machine()`` only says ``x86_64`` and ``platform.processor()`` is
empty on Linux, so neither tells a reader which CPU a figure came from. Timings
therefore compare only as ratios within one run on one CPU; absolute figures
from two JSON files compare only if their ``"cpu"`` objects agree.

:func:`machine_info` reads ``/proc/cpuinfo`` (model, vendor, family, SIMD flags),
asks numpy which of its dispatched CPU features it found and llvmlite which CPU
numba compiles for, and records the versions, the load average at call time and
the environment variables that override CPU feature detection. Every piece fails
soft: on another OS, or without numpy/numba, the piece is ``None``.

Used by the scripts in this directory, run as ``python benchmarks/bench_x.py``
(this directory is then ``sys.path[0]``) or imported as ``benchmarks.bench_x``.
"""

from __future__ import annotations

import os
import platform
from importlib import metadata

# x86 flags of /proc/cpuinfo that decide the vector width of numpy and numba loops
X86_SIMD = (
    "sse2",
    "sse4_2",
    "avx",
    "avx2",
    "fma",
    "avx512f",
    "avx512dq",
    "avx512bw",
    "avx512vl",
    "avx512_vnni",
)
# aarch64 "Features" of /proc/cpuinfo
ARM_SIMD = ("asimd", "sve", "sve2")
# environment variables that override the CPU features a library detects
ENV_OVERRIDES = (
    "NPY_DISABLE_CPU_FEATURES",
    "NPY_ENABLE_CPU_FEATURES",
    "OPENBLAS_CORETYPE",
)


def _soft(fn, *args):
    """``fn(*args)``, or ``None`` if it raises (another OS, a missing package)."""
    try:
        return fn(*args)
    except Exception:
        return None


def _cpuinfo() -> dict[str, str]:
    """The ``key: value`` lines of /proc/cpuinfo (Linux only), first occurrence of each
    key kept: the first processor's, on the assumption that all cores are alike."""
    out: dict[str, str] = {}
    with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as fh:
        for line in fh:
            key, sep, value = line.partition(":")
            if not sep:
                continue
            key = key.strip()
            if key and key not in out:
                out[key] = value.strip()
    return out


def _cpu_model(info: dict[str, str]) -> str | None:
    name = info.get("model name") or info.get("Model name") or info.get("Hardware")
    return name or platform.processor() or platform.machine() or None


def _simd(info: dict[str, str]) -> list[str] | None:
    if "flags" in info:
        flags = set(info["flags"].split())
        return [f for f in X86_SIMD if f in flags]
    if "Features" in info:
        flags = set(info["Features"].split())
        return [f for f in ARM_SIMD if f in flags]
    return None


def _numpy_features() -> tuple[list[str], list[str]]:
    try:
        from numpy._core import _multiarray_umath as mu
    except ImportError:  # numpy < 2
        from numpy.core import _multiarray_umath as mu
    found = [f for f in mu.__cpu_dispatch__ if mu.__cpu_features__.get(f)]
    return found, list(mu.__cpu_baseline__)


def _numba_cpu() -> dict:
    """The CPU numba compiles for: llvmlite's host CPU, and the overrides that replace it."""
    try:
        import llvmlite.binding as ll

        host = ll.get_host_cpu_name()
    except Exception:
        host = None
    return {
        "host": host,
        "NUMBA_CPU_NAME": os.environ.get("NUMBA_CPU_NAME"),
        "NUMBA_CPU_FEATURES": os.environ.get("NUMBA_CPU_FEATURES"),
    }


def _version(dist: str) -> str | None:
    return _soft(metadata.version, dist)


def machine_info() -> dict:
    """The CPU, SIMD features, library versions and load of this machine, as a
    JSON-ready dict (each entry ``None`` where it cannot be read)."""
    info = _soft(_cpuinfo) or {}
    numpy_found = _soft(_numpy_features)
    load = _soft(os.getloadavg)
    return {
        "cpu_model": _soft(_cpu_model, info),
        "cpu_vendor": info.get("vendor_id") or info.get("CPU implementer"),
        "cpu_family": info.get("cpu family") or info.get("CPU architecture"),
        "cpu_model_id": info.get("model") or info.get("CPU part"),
        "cores": os.cpu_count(),
        "simd": _soft(_simd, info),
        "numpy_dispatch": numpy_found[0] if numpy_found else None,
        "numpy_baseline": numpy_found[1] if numpy_found else None,
        "numba_cpu": _soft(_numba_cpu),
        "platform": _soft(platform.platform),
        "machine": _soft(platform.machine),
        "python": platform.python_version(),
        "numpy": _version("numpy"),
        "numba": _version("numba"),
        "load_average": list(load) if load else None,
        "env": {k: os.environ[k] for k in ENV_OVERRIDES if k in os.environ},
    }


if __name__ == "__main__":
    import json

    print(json.dumps(machine_info(), indent=2))
