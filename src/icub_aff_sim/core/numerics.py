"""The pinned numeric kernels: one floating-point path for a trial on every x86-64 CPU.

Three libraries pick their kernels by CPU model at load time, and a trial's contacts
amplify their last-bit differences into centimetres (the paper config at one repetition:
45 of 48 trials move, by up to 3.1 cm from OpenBLAS's kernel alone and 16.9 cm from
glibc's libm):

- OpenBLAS (NumPy's and SciPy's bundled copies): the IK's matrix products. Pinned to its
  ``Sandybridge`` kernels, which need only AVX; MuJoCo's own x86-64 build already needs
  AVX, so every machine that can run a trial has them. One thread: the thread count
  changes how a product is split, and with it the rounding.
- glibc's libm: ``sin``, ``cos``, ``exp``, ``pow``, ``atan2``... have FMA variants chosen
  on CPUs with FMA and AVX2 (MuJoCo's kinematics and NumPy call them). Pinned to the
  plain variants (``GLIBC_TUNABLES=glibc.cpu.hwcaps=-FMA,-FMA4``), which every x86-64 CPU
  runs.
- NumPy's SIMD dispatch: pinned to its baseline (``NPY_DISABLE_CPU_FEATURES``), so AVX2
  and AVX-512 loops (AVX-512's SVML transcendentals among them) are never chosen.

Every setting is read when a library loads (glibc's when the process starts), so a
process is pinned by starting it with :func:`pinned_environment`: the command line does
it by executing itself once more (:func:`reexec_pinned`), local workers inherit it, Ray
workers get it as their runtime environment. :func:`status` measures what a process
actually runs (the kernels OpenBLAS reports, NumPy's active dispatch targets, and libm
probed at inputs where its two variants differ), so a library user whose process was
started otherwise is told (:func:`note_unpinned`) and a run made under other numerics
is recognised by its fingerprint (:meth:`NumericsStatus.identity`).

Beyond x86-64 (arm64) the settings do not apply: a machine's trials are then the same
from run to run on it, and differ from other machines' in the last bits.
"""

from __future__ import annotations

import math
import os
import platform
import sys
import warnings
from dataclasses import dataclass
from functools import cache

#: OpenBLAS kernel set every machine that runs MuJoCo's x86-64 build has (AVX).
OPENBLAS_CORETYPE = "Sandybridge"
#: NumPy's dispatch targets above its x86-64 baseline (X86_V2), all disabled.
NUMPY_DISABLED = "X86_V3,X86_V4,AVX512_ICL,AVX512_SPR"
#: glibc CPU features whose libm variants are not taken (FMA3 and AMD's FMA4).
GLIBC_HWCAPS_OFF = ("-FMA", "-FMA4")
#: The MuJoCo release the stored trials (tests/data) and the lock were made with; another
#: build may round differently, so trials are then compared within a tolerance.
TESTED_MUJOCO = "4.0.1"
#: Set in a pinned environment; ``native`` there leaves the process as it was started.
MARKER = "ICUB_AFF_SIM_NUMERICS"
#: Set once the unpinned note was printed, so workers of the same run stay quiet.
NOTED = "ICUB_AFF_SIM_NUMERICS_NOTED"

#: Inputs at which glibc 2.36's plain and FMA libm variants differ (found by comparing
#: 20,000 random arguments under both), with each variant's result: (function, args,
#: plain, fma), as C99 hexadecimal floats.
LIBM_PROBES: tuple[tuple[str, tuple[str, ...], str, str], ...] = (
    ("sin", ("-0x1.c1b88167c0df6p+1",), "0x1.740f6cb2e3335p-2", "0x1.740f6cb2e3336p-2"),
    ("cos", ("-0x1.f65516d61ecc0p-1",), "0x1.1cb8524fff1c7p-1", "0x1.1cb8524fff1c8p-1"),
    ("exp", ("-0x1.708525269c822p+1",), "0x1.cc4974fddf3c8p-5", "0x1.cc4974fddf3c9p-5"),
    ("log", ("0x1.5b2e8586778aap+0",), "0x1.37fba61592117p-2", "0x1.37fba61592118p-2"),
    ("atan2", ("-0x1.b1eeb0de5c288p-1", "0x1.29c1ac940e24fp+1"), "-0x1.65c5eb3d0e991p-2",
     "-0x1.65c5eb3d0e992p-2"),
    ("pow", ("0x1.815afef08fe2bp+0", "-0x1.b61c50c780ed0p-1"), "0x1.68d0123de0a08p-1",
     "0x1.68d0123de0a09p-1"),
)


def is_x86_64() -> bool:
    return platform.machine().lower() in ("x86_64", "amd64")


def _hwcaps_merged(tunables: str) -> str:
    """``GLIBC_TUNABLES`` with the libm features switched off, keeping any other tunables."""
    parts = [p for p in tunables.split(":") if p]
    for i, part in enumerate(parts):
        if part.startswith("glibc.cpu.hwcaps="):
            have = [c for c in part.split("=", 1)[1].split(",") if c]
            parts[i] = "glibc.cpu.hwcaps=" + ",".join(
                have + [c for c in GLIBC_HWCAPS_OFF if c not in have])
            break
    else:
        parts.append("glibc.cpu.hwcaps=" + ",".join(GLIBC_HWCAPS_OFF))
    return ":".join(parts)


#: The variables a pinned process is started with (their values: pinned_variables).
VARIABLES = ("OPENBLAS_CORETYPE", "OPENBLAS_NUM_THREADS", "NPY_DISABLE_CPU_FEATURES",
             "GLIBC_TUNABLES", MARKER)


def pinned_variables(env: dict[str, str] | None = None) -> dict[str, str]:
    """The pinned settings of :data:`VARIABLES` for a process whose environment is
    ``env`` (default: this process's; its other glibc tunables are kept): for Ray's
    runtime_env and the shell (``icub-aff-sim numerics --env``). None beyond x86-64 (the
    settings are x86-64's) or with ``ICUB_AFF_SIM_NUMERICS=native``."""
    env = os.environ if env is None else env
    if not is_x86_64() or env.get(MARKER) == "native":
        return {}
    return {
        "OPENBLAS_CORETYPE": OPENBLAS_CORETYPE,
        "OPENBLAS_NUM_THREADS": "1",
        "NPY_DISABLE_CPU_FEATURES": NUMPY_DISABLED,
        "GLIBC_TUNABLES": _hwcaps_merged(env.get("GLIBC_TUNABLES", "")),
        MARKER: "pinned",
    }


def pinned_environment(env: dict[str, str] | None = None) -> dict[str, str]:
    """A copy of ``env`` (default: this process's) with the pinned settings: what a
    process must be started with for its trials to be the same on every x86-64 CPU."""
    env = dict(os.environ if env is None else env)
    return {**env, **pinned_variables(env)}


def _started_with(env: dict[str, str]) -> bool:
    return all(env.get(k) == v for k, v in pinned_variables(env).items())


def reexec_pinned(argv: list[str] | None = None) -> None:
    """Execute this process again with the pinned environment unless it was started
    with it (x86-64 only; once: the new process is started with it). Call it before
    NumPy is imported; it does not return when it executes."""
    if not is_x86_64() or os.environ.get(MARKER) == "native":
        return
    if _started_with(dict(os.environ)):
        return
    argv = list(sys.orig_argv if argv is None else argv)
    sys.stdout.flush()
    sys.stderr.flush()
    os.execve(sys.executable, [sys.executable, *argv[1:]], pinned_environment())


@dataclass(frozen=True)
class NumericsStatus:
    """What this process computes with, as measured."""

    machine: str
    libc: str  #: e.g. "glibc 2.36"
    blas: tuple[str, ...]  #: per BLAS library: "openblas 0.3.31 Sandybridge x1"
    numpy_dispatch: tuple[str, ...]  #: NumPy's active dispatch targets above its baseline
    libm: str  #: "plain", "fma", or "unknown" (a libm whose probes match neither)
    mujoco: str = TESTED_MUJOCO  #: the MuJoCo release loaded

    @property
    def tested(self) -> bool:
        """Pinned, with the MuJoCo release the stored trials were made with: trials equal
        the stored ones bit for bit."""
        return self.pinned and self.mujoco == TESTED_MUJOCO

    @property
    def pinned(self) -> bool:
        return (self.machine in ("x86_64", "amd64") and not self.numpy_dispatch
                and self.libm == "plain" and bool(self.blas)
                and all(f" {OPENBLAS_CORETYPE} " in f"{b} " for b in self.blas))

    def problems(self) -> list[str]:
        """What differs from the pinned numerics, one phrase each (empty when pinned)."""
        if self.machine not in ("x86_64", "amd64"):
            return [f"a {self.machine} machine (the pinned kernels are x86-64's)"]
        out = [f"BLAS {b}" for b in self.blas if f" {OPENBLAS_CORETYPE} " not in f"{b} "]
        if not self.blas:
            out.append("no OpenBLAS found")
        if self.numpy_dispatch:
            out.append("NumPy dispatching to " + " ".join(self.numpy_dispatch))
        if self.libm != "plain":
            out.append(f"libm's {self.libm} variants")
        return out

    def build_note(self) -> str | None:
        """One phrase when MuJoCo is another release than the tested one, else None."""
        if self.mujoco == TESTED_MUJOCO:
            return None
        return (f"MuJoCo {self.mujoco}, not the tested {TESTED_MUJOCO}: trials may differ from "
                "the stored ones in the last bits")

    def identity(self) -> str:
        """What a run's trials depend on here, for its fingerprint: the same on every
        pinned x86-64 machine with this glibc."""
        if self.pinned:
            return f"x86_64 {self.libc} pinned:{OPENBLAS_CORETYPE}/baseline/plain"
        return (f"{self.machine} {self.libc} blas:{'+'.join(self.blas) or 'none'} "
                f"numpy:{'+'.join(self.numpy_dispatch) or 'baseline'} libm:{self.libm}")

    def as_dict(self) -> dict:
        return {"machine": self.machine, "libc": self.libc, "blas": list(self.blas),
                "numpy_dispatch": list(self.numpy_dispatch), "libm": self.libm,
                "mujoco": self.mujoco, "pinned": self.pinned, "tested": self.tested}


def _libm_variant() -> str:
    results = []
    for name, args, plain, fma in LIBM_PROBES:
        got = getattr(math, name)(*map(float.fromhex, args)).hex()
        results.append("plain" if got == plain else "fma" if got == fma else "unknown")
    return results[0] if len(set(results)) == 1 else "unknown"


def _blas_kernels() -> tuple[str, ...]:
    from threadpoolctl import threadpool_info

    out = []
    for lib in threadpool_info():
        if lib.get("user_api") != "blas":
            continue
        out.append(f"{lib.get('internal_api')} {lib.get('version')} "
                   f"{lib.get('architecture') or '?'} x{lib.get('num_threads')}")
    return tuple(sorted(out))


@cache
def status() -> NumericsStatus:
    """Measure this process's numerics (imports NumPy; the BLAS thread count is the
    process's, before any threadpool limit)."""
    from importlib import metadata

    import numpy  # noqa: F401  (loads the BLAS libraries threadpoolctl reports)
    from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__

    lib, ver = platform.libc_ver()
    dispatch = tuple(f for f in __cpu_dispatch__ if __cpu_features__.get(f))
    blas = tuple(b.rsplit(" x", 1)[0] for b in _blas_kernels())
    try:
        mujoco = metadata.version("mujoco")
    except metadata.PackageNotFoundError:
        mujoco = "none"
    return NumericsStatus(platform.machine().lower(), f"{lib or 'libc'} {ver or '?'}",
                          blas, dispatch, _libm_variant(), mujoco)


def unpinned_note() -> str | None:
    """One line saying why this process's trials may differ from other machines', or None."""
    s = status()
    if os.environ.get(MARKER) == "native":
        return None
    if s.pinned:
        return None if s.build_note() is None else f"numerics: {s.build_note()}"
    if not is_x86_64():
        return (f"numerics: {s.machine}: trials are the same run to run on this machine, not "
                f"bit for bit those of x86-64 machines (pinned kernels are x86-64's)")
    return ("numerics: not pinned (" + "; ".join(s.problems()) + "): trials are the same run "
            "to run on this CPU model only; start Python with the variables of "
            "`icub-aff-sim numerics --env` (the command line sets them itself)")


class NumericsWarning(UserWarning):
    """The process computes with other kernels than the pinned ones."""


def take_note() -> str | None:
    """:func:`unpinned_note`, once per run: the workers of the run inherit the flag that
    keeps them quiet."""
    if os.environ.get(NOTED):
        return None
    os.environ[NOTED] = "1"
    return unpinned_note()


def note_unpinned() -> None:
    """Warn once per run when the numerics are not pinned."""
    note = take_note()
    if note is not None:
        warnings.warn(note, NumericsWarning, stacklevel=3)


__all__ = [
    "GLIBC_HWCAPS_OFF",
    "NUMPY_DISABLED",
    "OPENBLAS_CORETYPE",
    "VARIABLES",
    "NumericsStatus",
    "NumericsWarning",
    "note_unpinned",
    "pinned_environment",
    "pinned_variables",
    "reexec_pinned",
    "status",
    "take_note",
    "unpinned_note",
]
