"""Loader of the compiled kernel kernel.c (shared object _kernel<EXTENSION_SUFFIX> beside this
file, built by setuptools at install) and the argument checks of its thin wrappers.

The C functions take raw pointers, so every wrapper checks dtype, contiguity and shape first
(here, cheaply): a wrong array is a TypeError or ValueError, never memory corruption. No
compilation happens at run time.
"""
from __future__ import annotations

import ctypes
import importlib.machinery
from pathlib import Path

import numpy as np
from numpy.ctypeslib import ndpointer

_HERE = Path(__file__).resolve().parent


def _find() -> Path:
    for suffix in importlib.machinery.EXTENSION_SUFFIXES:
        path = _HERE / f"_kernel{suffix}"
        if path.is_file():
            return path
    raise ImportError(
        f"the compiled kernel of rpr_flex_ros (rpr_flex_ros/model/_kernel*.so from kernel.c) "
        f"is missing in {_HERE}: build it with `make setup` (or `pip install -e .`)")


lib = ctypes.CDLL(str(_find()))

F64 = ndpointer(np.float64, flags="C_CONTIGUOUS")
I64 = ndpointer(np.int64, flags="C_CONTIGUOUS")
F64W = ndpointer(np.float64, flags="C_CONTIGUOUS,WRITEABLE")
I64W = ndpointer(np.int64, flags="C_CONTIGUOUS,WRITEABLE")
DBL, LONG, INT = ctypes.c_double, ctypes.c_int64, ctypes.c_int
LONGP, DBLP = ctypes.POINTER(ctypes.c_int64), ctypes.POINTER(ctypes.c_double)
VOIDP = ctypes.c_void_p


def addr(a: np.ndarray) -> int:
    """Data address of an array already checked by arg_in / arg_out, for a c_void_p argument
    of the per-interval calls (~1 us, where ndpointer's from_param costs ~3-5 us). The
    caller keeps the array referenced through the C call."""
    try:
        return ctypes.addressof(ctypes.c_char.from_buffer(a))
    except (TypeError, ValueError):  # read-only or empty: the slower general route
        return a.ctypes.data


def declare(name: str, restype, *argtypes):
    fn = getattr(lib, name)
    fn.restype, fn.argtypes = restype, list(argtypes)
    return fn


def arg_in(a, name: str, size: int | None = None, shape: tuple | None = None,
           dtype=np.float64) -> np.ndarray:
    """An input as a C-contiguous array of dtype (copied only if needed), at least `size`
    elements, or exactly `shape`."""
    a = np.ascontiguousarray(a, dtype)
    if shape is not None and a.shape != shape:
        raise ValueError(f"{name}: expected shape {shape}, got {a.shape}")
    if size is not None and a.size < size:
        raise ValueError(f"{name}: expected at least {size} values, got {a.size}")
    return a


def arg_out(a, name: str, size: int | None = None, shape: tuple | None = None,
            dtype=np.float64) -> np.ndarray:
    """An output filled in place: must already be a writeable C-contiguous array of dtype
    with at least `size` elements, or exactly `shape`."""
    if not isinstance(a, np.ndarray) or a.dtype != dtype or not a.flags.c_contiguous \
            or not a.flags.writeable:
        what = (f"{a.dtype} array of shape {a.shape}, C-contiguous={a.flags.c_contiguous}"
                if isinstance(a, np.ndarray) else type(a).__name__)
        raise TypeError(f"{name}: expected a writeable C-contiguous {np.dtype(dtype)} array, "
                        f"got {what}")
    if shape is not None and a.shape != shape:
        raise ValueError(f"{name}: expected shape {shape}, got {a.shape}")
    if size is not None and a.size < size:
        raise ValueError(f"{name}: expected at least {size} values, got {a.size}")
    return a


def params(ipar, fpar, chains=None, modal=None):
    """Checked packed parameters (see dynamics.pack) and (n, r, N, mc)."""
    ipar = arg_in(ipar, "ipar", shape=(9,), dtype=np.int64)
    n, r = int(ipar[0]), int(ipar[1])
    if n < 1 or r < 0 or not 0 <= int(ipar[2]) < n:
        raise ValueError(f"ipar: invalid layout {ipar.tolist()}")
    fpar = arg_in(fpar, "fpar", shape=(14,))
    if chains is not None:
        chains = arg_in(chains, "chains", shape=(n, 3))
    if modal is not None:
        modal = arg_in(modal, "modal", shape=(5, r))
    return ipar, fpar, chains, modal, n, r, 2 * n + 3 + n * r, 2 * n + (0 if ipar[4] else 3)
