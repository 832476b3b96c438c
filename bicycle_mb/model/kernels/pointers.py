"""Pinocchio's result arrays, read in compiled code through addresses the workspace holds.

Every array passed from Python into a compiled function costs a type check and a conversion, about
30-40 ns per array per call (measured).  The evaluation's two hottest stages read the same three
Pinocchio arrays at every call: the Jacobian ``J`` (6 x n), the mass matrix ``M`` (n x n) and the
nonlinear effects ``h`` (n), all members of Pinocchio's ``Data`` that its algorithms write in
place.  So the workspace holds their addresses (``J_address``, ``M_address``, ``h_address``, set by
:func:`bind_pinocchio_arrays`) and those stages rebuild the arrays from them
(:func:`float64_pointer` with numba's ``farray``/``carray``), which costs nothing per call.

What makes that safe: eigenpy maps ``Data.J``, ``Data.M`` and ``Data.nle`` without copying, and
Pinocchio never reallocates them (their sizes are the model's, fixed when the ``Data`` is made);
:func:`bind_pinocchio_arrays` checks their type, dtype, shape and layout; the object that holds the
workspace (:class:`bicycle_mb.model.reduced_ode.ReducedODE`) also holds those views and their
``Data``, so the memory outlives every call.  A workspace whose addresses were never set holds zeros,
and the stages then refuse to run (they return their failure value) instead of reading address 0.
"""

from __future__ import annotations

import weakref

import numpy as np
from numba import types
from numba.extending import intrinsic

__all__ = ["float64_pointer", "bind_pinocchio_arrays"]


@intrinsic
def float64_pointer(typingctx, address):
    """The integer ``address`` as a pointer to float64 (for numba's ``carray`` / ``farray``)."""
    if not isinstance(address, types.Integer):
        return None
    pointer = types.CPointer(types.float64)

    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], context.get_value_type(pointer))

    return pointer(address), codegen


def _checked(name: str, array, shape: tuple[int, ...]) -> int:
    if not (type(array) is np.ndarray and array.dtype == np.float64 and array.shape == shape
            and array.flags.f_contiguous and array.flags.aligned):
        raise TypeError(f"Pinocchio's {name} is not a column-major float64 array of shape {shape} "
                        f"(got {type(array).__name__} {getattr(array, 'dtype', '')} "
                        f"{getattr(array, 'shape', '')}): the compiled stages cannot read it in place")
    return int(array.ctypes.data)


def bind_pinocchio_arrays(ws: np.ndarray, J: np.ndarray, M: np.ndarray, h: np.ndarray) -> None:
    """Store the addresses of Pinocchio's ``J``, ``M`` and ``h`` (views of one ``Data``) in the
    workspace ``ws``, after checking that they are what the stages read: float64, column-major, of
    shapes (6, n), (n, n), (n,) with n the workspace's coordinates.  The arrays (and so what they view)
    are kept alive as long as ``ws`` is.  A copy of ``ws`` holds the same addresses, but does not keep
    the arrays alive: it must not outlive ``ws``, or be bound anew (module docstring)."""
    n = ws["q"][0].shape[0]
    addresses = (_checked("Data.J", J, (6, n)), _checked("Data.M", M, (n, n)), _checked("Data.nle", h, (n,)))
    # (A finalizer holds its arguments until its object is collected: the arrays live as long as ws.)
    weakref.finalize(ws, _release_arrays, (J, M, h))
    ws["J_address"], ws["M_address"], ws["h_address"] = addresses


def _release_arrays(arrays) -> None:
    """(What the finalizer of a bound workspace calls: nothing; dropping ``arrays`` is the point.)"""
