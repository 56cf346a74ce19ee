"""Reading ``.npy`` files that may hold pickled objects without running code from them.

``np.load(allow_pickle=True)`` unpickles whatever the file says, and a crafted pickle calls any
function it names. Datasets that users download (AnyTop's ``cond.npy``: a dict of lists,
strings, numbers and arrays) need pickles, so they are read with an unpickler that resolves
only the globals such data is made of and refuses every other one.
"""

from __future__ import annotations

import pickle
from pathlib import Path
from typing import Any

import numpy as np

# What numpy writes for object arrays of plain data (numpy 1.x spells the core module
# ``numpy.core``, 2.x ``numpy._core``); nothing here can run a command or import a module.
ALLOWED_GLOBALS = frozenset(
    {
        ("numpy", "ndarray"),
        ("numpy", "dtype"),
        ("numpy.core.multiarray", "_reconstruct"),
        ("numpy._core.multiarray", "_reconstruct"),
        ("numpy.core.multiarray", "scalar"),
        ("numpy._core.multiarray", "scalar"),
        ("collections", "OrderedDict"),
        ("builtins", "set"),
        ("builtins", "frozenset"),
        ("builtins", "complex"),
        ("builtins", "slice"),
    }
)


class UnsafePickleError(ValueError):
    """A pickle that names a global outside :data:`ALLOWED_GLOBALS`."""


class _PlainDataUnpickler(pickle.Unpickler):
    def find_class(self, module: str, name: str) -> Any:
        if (module, name) not in ALLOWED_GLOBALS:
            raise UnsafePickleError(
                f"refuses to load {module}.{name} (only plain data: dicts, lists, strings, "
                "numbers and numpy arrays)"
            )
        return super().find_class(module, name)


def load_npy_plain(path: str | Path) -> np.ndarray:
    """The array in ``path``; an object array is unpickled with only plain-data globals.

    Raises :class:`UnsafePickleError` for any other global and ``ValueError`` for a file that
    is not a ``.npy`` array; the caller names the file."""
    with open(path, "rb") as f:
        version = np.lib.format.read_magic(f)
        if version == (1, 0):
            _, _, dtype = np.lib.format.read_array_header_1_0(f)
        elif version == (2, 0):
            _, _, dtype = np.lib.format.read_array_header_2_0(f)
        else:
            f.seek(0)
            return np.load(f, allow_pickle=False)
        if not dtype.hasobject:
            f.seek(0)
            return np.load(f, allow_pickle=False)
        try:
            out = _PlainDataUnpickler(f).load()
        except UnsafePickleError:
            raise
        except Exception as exc:  # a truncated or malformed pickle: the caller's one line
            raise ValueError(f"unreadable pickled array ({type(exc).__name__}: {exc})") from None
    if not isinstance(out, np.ndarray):
        raise ValueError(f"the pickle holds a {type(out).__name__}, not an array")
    return out


__all__ = ["ALLOWED_GLOBALS", "UnsafePickleError", "load_npy_plain"]
