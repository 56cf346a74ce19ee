"""Run our command lines under jemalloc (or tcmalloc) when one is installed.

On CPU, PyTorch's step time is partly page faults: glibc hands large freed blocks back to the
kernel, so every step's fresh activations fault their pages in again. jemalloc keeps them
(``retain``, no decay): the quickstart train step is ~12 % faster with it on our 2-core VM
(``reports/performance.md``). An allocator can only be chosen before the process starts, so a
CLI started as ``python -m nmb_lightning.<cli>`` re-executes itself once, with the library in
``LD_PRELOAD``, before anything heavy is imported (:func:`reexec_cli`, called from the package's
``__init__`` while ``-m`` is locating the module).

``NMB_ALLOCATOR``: ``auto`` (default: jemalloc, else tcmalloc, else the system's, silently),
``jemalloc`` / ``tcmalloc`` (warn when absent), ``system`` (never re-execute), or a path to a
shared library. Debian/Ubuntu: ``apt install libjemalloc2``.
"""

from __future__ import annotations

import glob
import os
import sys

ENV = "NMB_ALLOCATOR"
_DONE = "_NMB_ALLOCATOR_PRELOADED"  # set in the re-executed process: never loop
CLIS = ("train", "blend", "evaluate", "preprocess", "bench")  # the heavy entry points
_PATTERNS = {
    "jemalloc": ("libjemalloc.so.2", "libjemalloc.so"),
    "tcmalloc": ("libtcmalloc_minimal.so.4", "libtcmalloc.so.4", "libtcmalloc_minimal.so"),
}
_DIRS = (
    "/usr/lib/x86_64-linux-gnu",
    "/usr/lib/aarch64-linux-gnu",
    "/usr/lib64",
    "/usr/lib",
    "/usr/local/lib",
    "/opt/homebrew/lib",
)
# keep freed pages mapped: the point of preloading it (jemalloc's defaults return them)
JEMALLOC_CONF = "retain:true,dirty_decay_ms:-1,muzzy_decay_ms:-1,background_thread:false"


def find_library(name: str) -> str | None:
    """The first installed shared library of allocator ``name`` (jemalloc, tcmalloc)."""
    roots = list(_DIRS)
    if sys.prefix:  # a conda env or a venv with its own lib/
        roots.insert(0, os.path.join(sys.prefix, "lib"))
    for lib in _PATTERNS[name]:
        for root in roots:
            hits = sorted(glob.glob(os.path.join(root, lib)))
            if hits:
                return hits[0]
    return None


def choose(setting: str | None) -> tuple[str | None, str | None]:
    """(library path or None, warning or None) for an ``NMB_ALLOCATOR`` value."""
    setting = (setting or "auto").strip()
    if setting.lower() in ("system", "none", "off", "0", "glibc"):
        return None, None
    if setting.lower() == "auto":
        for name in _PATTERNS:
            lib = find_library(name)
            if lib:
                return lib, None
        return None, None
    if setting.lower() in _PATTERNS:
        lib = find_library(setting.lower())
        if lib is None:
            return None, (
                f"{ENV}={setting}: no lib{setting.lower()} found (apt install libjemalloc2 / "
                "libtcmalloc-minimal4); using the system allocator"
            )
        return lib, None
    if os.path.isfile(setting):
        return setting, None
    return None, (
        f"{ENV}={setting}: not auto, system, jemalloc, tcmalloc or an existing library file; "
        "using the system allocator"
    )


def active() -> str:
    """The allocator this process runs with, read from its own memory map."""
    try:
        with open("/proc/self/maps") as f:
            maps = f.read()
    except OSError:
        return "unknown"
    for name in _PATTERNS:
        if f"lib{name}" in maps:
            return name
    return "system"


def preload_env(lib: str, env: dict[str, str]) -> dict[str, str]:
    """``env`` with ``lib`` preloaded (and jemalloc told to keep its pages)."""
    out = dict(env)
    out["LD_PRELOAD"] = ":".join(p for p in (lib, env.get("LD_PRELOAD", "")) if p)
    if "jemalloc" in os.path.basename(lib):
        out.setdefault("MALLOC_CONF", JEMALLOC_CONF)
    out[_DONE] = lib
    return out


def reexec_cli() -> None:
    """Re-execute ``python -m nmb_lightning.<heavy cli> ...`` under the chosen allocator.

    Does nothing for library use, other modules, non-Linux systems, a process already
    re-executed, or when no allocator is found; a failed exec leaves the process running as is.
    """
    argv = getattr(sys, "orig_argv", None)
    if not argv or os.environ.get(_DONE) or not sys.platform.startswith("linux"):
        return
    try:
        module = argv[argv.index("-m") + 1]
    except (ValueError, IndexError):
        return
    if module.removeprefix("nmb_lightning.").split(".")[0] not in CLIS or not module.startswith(
        "nmb_lightning."
    ):
        return
    lib, warning = choose(os.environ.get(ENV))
    if warning:
        print(f"warning: {warning}", file=sys.stderr)
    if lib is None or lib in os.environ.get("LD_PRELOAD", ""):
        return
    try:
        sys.stdout.flush()
        sys.stderr.flush()
        os.execve(sys.executable, [sys.executable, *argv[1:]], preload_env(lib, dict(os.environ)))
    except OSError as exc:  # keep running with the system allocator
        print(f"warning: could not re-execute with {lib}: {exc}", file=sys.stderr)
