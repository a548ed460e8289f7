"""One OpenBLAS kernel for the whole test run, so that bit-for-bit checks hold across machines.

numpy's OpenBLAS picks its kernel for the CPU it loads on (Haswell for AVX2, SkylakeX for
AVX-512, ...), and the kernels round sums differently in the last bits: the recorded behaviour
reference (tests/speed_reference.py) would then pass on one machine and fail on another. Importing
this module before numpy pins the Haswell kernel on every x86-64 CPU that can run it; elsewhere
(no AVX2, or another architecture) OpenBLAS keeps its own choice and ``core_name`` says which.
"""

import os
import platform

PINNED_CORE = "Haswell"
# A kernel the environment already names wins over the pin (to check another kernel on purpose);
# kept so that a mismatch can be blamed on it rather than on the import order.
PRESET_CORE = os.environ.get("OPENBLAS_CORETYPE")


def _has_avx2() -> bool:
    try:
        with open("/proc/cpuinfo") as f:
            return " avx2" in f.read()
    except OSError:
        return False


def can_pin() -> bool:
    """Whether this machine can run the pinned kernel."""
    return platform.machine().lower() in ("x86_64", "amd64") and _has_avx2()


if can_pin():
    os.environ.setdefault("OPENBLAS_CORETYPE", PINNED_CORE)


def core_name() -> str | None:
    """The kernel numpy's OpenBLAS runs here (None if it cannot be asked)."""
    import ctypes
    import glob

    import numpy as np

    libs = glob.glob(os.path.join(os.path.dirname(np.__file__), os.pardir, "numpy.libs", "*openblas*"))
    for path in libs:
        lib = ctypes.CDLL(path)
        for name in ("scipy_openblas_get_corename64_", "scipy_openblas_get_corename", "openblas_get_corename"):
            getter = getattr(lib, name, None)
            if getter is not None:
                getter.restype = ctypes.c_char_p
                return getter().decode()
    return None
