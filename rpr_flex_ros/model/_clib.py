"""Loader of the compiled kernel (rpr_flex_ros/model/kernel/*.c behind kernel.h, built by
setuptools at install as _kernel<EXTENSION_SUFFIX> beside this file), the one Python mirror
of its structs, and the argument checks of the thin wrappers.

The C functions take raw pointers, so every wrapper checks dtype, contiguity and shape first
(here, cheaply): a wrong array is a TypeError or ValueError, never memory corruption. The
struct mirrors are checked against the kernel's own sizeof at import, and the names of the
statuses, methods, actuations, counters and layout entries are read from the kernel's tables,
so Python holds no copy of kernel.h's enums. No compilation happens at run time.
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
        f"the compiled kernel of rpr_flex_ros (rpr_flex_ros/model/_kernel*.so from kernel/*.c) "
        f"is missing in {_HERE}: build it with `make setup` (or `pip install -e .`)")


lib = ctypes.CDLL(str(_find()))

F64 = ndpointer(np.float64, flags="C_CONTIGUOUS")
F64W = ndpointer(np.float64, flags="C_CONTIGUOUS,WRITEABLE")
DBL, LONG, INT = ctypes.c_double, ctypes.c_int64, ctypes.c_int
DBLP, VOIDP = ctypes.POINTER(ctypes.c_double), ctypes.c_void_p
_I64, _F64, _PTR = ctypes.c_int64, ctypes.c_double, ctypes.c_void_p


class Model(ctypes.Structure):
    """rpr_model of kernel.h (field comments there); pointers are data addresses of arrays the
    owner (dynamics.Packed) keeps alive."""
    _fields_ = [("n", _I64), ("r", _I64), ("driven", _I64), ("axial_term", _I64),
                ("actuation", _I64),
                ("length", _F64), ("mass", _F64), ("cylinder_inertia", _F64),
                ("platform_mass", _F64), ("platform_inertia", _F64),
                ("attachment_radius", _F64), ("load", _F64 * 3), ("harmonic", _F64 * 3),
                ("harmonic_omega", _F64), ("harmonic_phase", _F64),
                ("chains", _PTR), ("mean", _PTR), ("moment", _PTR), ("tip", _PTR),
                ("stiffness", _PTR), ("damping", _PTR), ("n_actuated", _I64),
                ("actuated", _I64 * 3)]


class RunOptions(ctypes.Structure):
    """rpr_run_options of kernel.h."""
    _fields_ = [("method", _I64), ("rtol", _F64), ("atol", _F64), ("max_residual", _F64),
                ("max_steps", _I64), ("projection_iterations", _I64)]


class Reference(ctypes.Structure):
    """rpr_reference of kernel.h: the built-in circle of Eq (22)."""
    _fields_ = [("centre", _F64 * 2), ("radius", _F64), ("omega", _F64),
                ("orientation", _F64)]


def declare(name: str, restype, *argtypes):
    fn = getattr(lib, name)
    fn.restype, fn.argtypes = restype, list(argtypes)
    return fn


def _names(function: str) -> dict[str, int]:
    """{name: id} of a kernel table, read until its NULL."""
    fn = declare(function, ctypes.c_char_p, LONG)
    out, i = {}, 0
    while (name := fn(i)) is not None:
        out[name.decode()] = i
        i += 1
    return out


STATS = _names("rpr_stat_name")             # counters of a run: accepted, rejected, ...
LAYOUT = _names("rpr_layout_name")          # entries of rpr_layout: coordinates, rho, ...


class RunIO(ctypes.Structure):
    """rpr_run_io of kernel.h; pointers into arrays the owner (integrator.Grid) keeps."""
    _fields_ = [("y", _PTR), ("t_grid", _PTR), ("n_grid", _I64), ("drives", _PTR),
                ("reference", _PTR), ("out_y", _PTR), ("out_lam", _PTR), ("out_res", _PTR),
                ("workspace", _PTR), ("workspace_size", _I64), ("memory", _PTR),
                ("memory_size", _I64), ("h", _F64), ("k", _I64),
                ("stats", _I64 * len(STATS)), ("stroke_chain", _I64)]


def _check_layout() -> None:
    sizes = (LONG * 4)()
    declare("rpr_struct_sizes", None, ctypes.POINTER(LONG))(sizes)
    ours = tuple(ctypes.sizeof(s) for s in (Model, RunOptions, RunIO, Reference))
    if tuple(sizes) != ours:
        raise ImportError(f"the compiled kernel's structs (sizes {tuple(sizes)}) do not match "
                          f"_clib.py's mirrors {ours}: rebuild it with `make setup`")


_check_layout()
STATUS = _names("rpr_status_name")          # ok, singular, ..., no_memory, bad_option
METHODS = _names("rpr_method_name")         # integrators: dop853, ...
ACTUATIONS = _names("rpr_actuation_name")   # actuation modes: prescribed, ...
_rows = declare("rpr_actuation_rows", LONG, LONG)
ACTUATION_ROWS = {name: int(_rows(i)) for name, i in ACTUATIONS.items()}  # driving rows
_layout = declare("rpr_layout", LONG, VOIDP, ctypes.POINTER(LONG))


def layout(model_address: int) -> dict[str, int]:
    """The kernel's layout of a model's vectors ({LAYOUT name: index or count}), for the test
    against layout.Layout."""
    out = (LONG * len(LAYOUT))()
    check_status(_layout(model_address, out), "layout")
    return {name: int(out[i]) for name, i in LAYOUT.items()}


def check_status(status: int, what: str) -> None:
    """Raise for a failed checked entry point (MemoryError when out of memory)."""
    if status == STATUS["no_memory"]:
        raise MemoryError(f"{what}: out of memory")
    if status != STATUS["ok"]:
        raise RuntimeError(f"{what}: kernel status {status}")


def addr(a: np.ndarray) -> int:
    """Data address of an array already checked by arg_in / arg_out, for a c_void_p argument
    or struct field (~1 us, where ndpointer's from_param costs ~3-5 us). The caller keeps
    the array referenced through the C call."""
    try:
        return ctypes.addressof(ctypes.c_char.from_buffer(a))
    except (TypeError, ValueError):  # read-only or empty: the slower general route
        return a.ctypes.data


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
