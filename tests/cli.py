"""Run the package's command lines as a user does, without paying their imports every time.

A ``python -m nmb_lightning.<command> ...`` process spends ~8 s importing torch, Lightning and
torchmetrics before it reads its first argument, and the suite starts over a hundred of them.
:func:`run` and :class:`Popen` (drop-ins for the ``subprocess`` calls the tests made) run such a
command in a process forked from a server that imported those modules once (multiprocessing's
``forkserver`` with a preload list). The child is a process of its own like any other: its own
pid, process group when asked, environment (replaced whole), working directory, ``sys.argv``,
stdin from /dev/null, stdout/stderr in files read back as the pipes' text, its ``atexit``
handlers run at the end, and its exit status as ``subprocess`` reports it (negative for a
signal: a SIGKILL is -9). The server runs under the allocator the command lines re-execute
themselves with (:mod:`nmb_lightning.utils.allocator`), so the children do too.

What a fork cannot give, and where the tests use the real thing (``fork=False``, or a command
that is not ``-m nmb_lightning...``/``-m tests...``): warnings printed while the modules are
imported (the server printed them), environment variables read at import time, the
allocator's re-execution itself. ``NMB_TEST_FORK=0`` runs every command as a real subprocess.

The server imports only modules and runs no tensor work, so no OpenMP pool exists to be lost
across ``fork``; the children start their own.
"""

from __future__ import annotations

import atexit
import io
import logging
import multiprocessing
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
import weakref
from pathlib import Path
from typing import Any

PIPE, DEVNULL, STDOUT = subprocess.PIPE, subprocess.DEVNULL, subprocess.STDOUT
PRELOAD = (  # what every command imports first; the rest of the package imports fast after them
    "torch",
    "lightning",
    "torchmetrics",
    "hydra",
    "wandb",
    "nmb_lightning.lit",
    "nmb_lightning.blending",
    "nmb_lightning.evaluation",
    "nmb_lightning.data.datamodule",
    "nmb_lightning.commands.train",
)
_FORKABLE = ("nmb_lightning", "tests.")
_ctx: Any = None


def _context():
    """The forkserver context, its server started on first use under the CLIs' allocator."""
    global _ctx
    if _ctx is None:
        from nmb_lightning.utils import allocator

        ctx = multiprocessing.get_context("forkserver")
        ctx.set_forkserver_preload(list(PRELOAD))
        lib, _ = allocator.choose(os.environ.get(allocator.ENV))
        saved = dict(os.environ)
        if lib:
            os.environ.update(allocator.preload_env(lib, saved))
            os.environ["_NMB_TEST_SERVER_PRELOAD"] = lib
        try:
            from multiprocessing import forkserver

            forkserver.ensure_running()
        finally:
            os.environ.clear()
            os.environ.update(saved)
        _ctx = ctx
    return _ctx


# read when a process starts or imports, so a command given other values runs as a real one
_AT_START = ("NMB_ALLOCATOR", "LD_PRELOAD", "MALLOC_CONF", "MKL_NUM_THREADS", "PYTHONPATH")


def forkable(cmd: list[str], env: dict | None = None) -> bool:
    """A ``python -m nmb_lightning...``/``tests...`` command line whose start-up settings are
    the server's (``NMB_TEST_FORK=0``: none is)."""
    env = os.environ if env is None else env
    return (
        os.environ.get("NMB_TEST_FORK", "1") != "0"
        and len(cmd) >= 3
        and cmd[0] == sys.executable
        and cmd[1] == "-m"
        and cmd[2].startswith(_FORKABLE)
        and all(env.get(k) == os.environ.get(k) for k in _AT_START)
    )


def _child(argv, env, cwd, out, err, new_session, preexec) -> None:
    """In the forked process: become the command line, run it, exit as Python would."""
    import runpy
    import traceback

    if new_session:
        os.setsid()
    lib = os.environ.get("_NMB_TEST_SERVER_PRELOAD")  # the server's own environment
    os.environ.clear()
    os.environ.update(env)
    if lib:  # what the command's own subprocesses inherit from a re-executed CLI
        from nmb_lightning.utils import allocator

        os.environ.update(allocator.preload_env(lib, dict(os.environ)))
    if os.environ.get("OMP_NUM_THREADS", "").isdigit():  # torch reads it once, at start
        import torch

        torch.set_num_threads(int(os.environ["OMP_NUM_THREADS"]))
    # The server's spawn-style start left this process's multiprocessing default at
    # "forkserver"; a command run as ``python -m`` starts with the platform's own ("fork" on
    # Linux), and a worker pool it makes must cost what it costs there.
    import multiprocessing

    multiprocessing.set_start_method(None, force=True)
    os.chdir(cwd)
    sys.path.insert(0, cwd)  # as ``python -m`` puts its working directory first
    for stream in (sys.stdout, sys.stderr):  # kept: handlers made at import hold them
        stream.flush()
    os.dup2(os.open(os.devnull, os.O_RDONLY), 0)
    os.dup2(os.open(out, os.O_WRONLY | os.O_APPEND), 1)
    if err == STDOUT:
        os.dup2(1, 2)
    else:
        os.dup2(os.open(err, os.O_WRONLY | os.O_APPEND), 2)
    _defer_import_time_handlers()
    if preexec is not None:
        preexec()
    code = 0
    try:
        sys.argv = list(argv[2:])
        runpy.run_module(argv[2], run_name="__main__", alter_sys=True)
    except SystemExit as e:
        if e.code is None:
            code = 0
        elif isinstance(e.code, int):
            code = e.code
        else:
            print(e.code, file=sys.stderr)
            code = 1
    except BaseException:
        traceback.print_exc()
        code = 1
    # the end of a real interpreter (multiprocessing's children skip it): non-daemon threads
    # and the functions registered with threading first (loky stops its workers there), then
    # atexit's (which join the remaining child processes)
    threading._shutdown()
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except Exception:
            pass
    os._exit(code & 0xFF)


class _DecideAtFirstRecord(logging.Handler):
    """Lightning decides when it is imported: with no root handler yet it prints through its
    own stderr handler, else it lets its records reach the root's (Hydra's ``INFO: ...``).
    The server imported it before any command configured logging; this handler makes that
    decision at the logger's first record instead, which is where a command that imports
    Lightning lazily (after Hydra's logging setup, or with none) would have made it."""

    def __init__(self, logger: logging.Logger):
        super().__init__()
        self._logger = logger

    def emit(self, record: logging.LogRecord) -> None:
        self._logger.removeHandler(self)
        if logging.getLogger().hasHandlers():
            self._logger.propagate = True  # the record goes on to the root's handlers
        else:
            own = logging.StreamHandler()
            self._logger.addHandler(own)
            own.handle(record)


def _defer_import_time_handlers() -> None:
    for name in ("lightning.pytorch", "lightning.fabric"):
        logger = logging.getLogger(name)
        plain = [h for h in logger.handlers if type(h) is logging.StreamHandler]
        if plain and not logger.propagate:
            for h in plain:
                logger.removeHandler(h)
            logger.addHandler(_DecideAtFirstRecord(logger))


class _Tail(io.TextIOBase):
    """A child's output file read as its pipe would be: a read at the end waits for more
    until the child has exited."""

    def __init__(self, path: str, proc: Popen):
        self._f = open(path, encoding="utf-8", errors="replace", newline=None)
        self._proc = weakref.ref(proc)  # the process's finalizer closes this file

    def _ended(self) -> bool:
        proc = self._proc()
        return proc is None or proc.poll() is not None

    def readable(self) -> bool:
        return True

    def readline(self, size: int = -1) -> str:
        line = ""
        while True:
            line += self._f.readline()
            if line.endswith("\n") or (self._ended() and not self._more()):
                return line
            if not self._more():
                time.sleep(0.05)

    def _more(self) -> bool:
        pos = self._f.tell()
        chunk = self._f.read(1)
        self._f.seek(pos)
        return bool(chunk)

    def read(self, size: int = -1) -> str:
        while not self._ended():
            time.sleep(0.05)
        return self._f.read()

    def __iter__(self):
        return self

    def __next__(self) -> str:
        line = self.readline()
        if not line:
            raise StopIteration
        return line

    def close(self) -> None:
        self._f.close()


def _cleanup(tails: list, folder: str) -> None:
    for t in tails:
        t.close()
    shutil.rmtree(folder, ignore_errors=True)


class Popen:
    """``subprocess.Popen`` for forkable command lines (else the real one is returned):
    ``stdout``/``stderr`` may be PIPE, DEVNULL, STDOUT (stderr) or None (inherited)."""

    def __new__(cls, cmd, *args, fork: bool = True, **kw):
        if not (fork and forkable(list(map(str, cmd)), kw.get("env"))) or args:
            return subprocess.Popen(cmd, *args, **kw)
        return super().__new__(cls)

    def __init__(
        self,
        cmd,
        *,
        fork: bool = True,
        cwd=None,
        env=None,
        stdout=None,
        stderr=None,
        text: bool = False,
        start_new_session: bool = False,
        preexec_fn=None,
        **unused: Any,
    ):
        if unused:
            raise TypeError(f"tests.cli.Popen does not support {sorted(unused)}")
        for name, how in (("stdout", stdout), ("stderr", stderr)):
            if how not in (None, PIPE, DEVNULL) and not (name == "stderr" and how == STDOUT):
                raise TypeError(f"tests.cli.Popen: {name}={how!r} is not supported (fork=False)")
        self.args = list(map(str, cmd))
        self._dir = tempfile.mkdtemp(prefix="cli-")
        self._text = text
        paths = {}
        for name, how in (("out", stdout), ("err", stderr)):
            if how == PIPE:
                paths[name] = os.path.join(self._dir, name)
                Path(paths[name]).touch()
            elif how == STDOUT and name == "err":
                paths[name] = STDOUT
            elif how is None:
                paths[name] = f"/proc/{os.getpid()}/fd/{1 if name == 'out' else 2}"
            else:
                paths[name] = os.devnull
        proc = _context().Process(
            target=_child,
            args=(
                self.args,
                dict(os.environ if env is None else env),
                str(cwd or os.getcwd()),
                paths["out"],
                paths["err"],
                start_new_session,
                preexec_fn,
            ),
        )
        proc.start()
        self._proc, self.pid, self.returncode = proc, proc.pid, None
        self.stdout = _Tail(paths["out"], self) if stdout == PIPE else None
        self.stderr = _Tail(paths["err"], self) if stderr == PIPE else None
        self._paths = paths
        tails = [t for t in (self.stdout, self.stderr) if t is not None]
        weakref.finalize(self, _cleanup, tails, self._dir)  # files closed, folder removed

    def __enter__(self) -> Popen:
        return self

    def __exit__(self, *exc) -> None:
        if self.poll() is None:
            self.kill()
        self.wait()

    def poll(self) -> int | None:
        if self.returncode is None and self._proc.exitcode is not None:
            self.returncode = self._proc.exitcode
        return self.returncode

    def wait(self, timeout: float | None = None) -> int:
        self._proc.join(timeout)
        if self.poll() is None:
            raise subprocess.TimeoutExpired(self.args, timeout)
        return self.returncode

    def communicate(self, input=None, timeout: float | None = None):
        if input is not None:
            raise TypeError("tests.cli.Popen: the command's stdin is /dev/null (fork=False)")
        self.wait(timeout)
        out, err = (s.read() if s is not None else None for s in (self.stdout, self.stderr))
        if not self._text:
            out, err = (x.encode() if x is not None else None for x in (out, err))
        return out, err

    def send_signal(self, sig: int) -> None:
        if self.poll() is None:
            os.kill(self.pid, sig)

    def kill(self) -> None:
        self._proc.kill()

    def terminate(self) -> None:
        self._proc.terminate()


def run(
    cmd,
    *,
    fork: bool = True,
    capture_output: bool = False,
    timeout: float | None = None,
    check: bool = False,
    input=None,
    **kw: Any,
) -> subprocess.CompletedProcess:
    """``subprocess.run`` for the tests: a forkable command line runs forked (module doc)."""
    cmd = list(map(str, cmd))
    if not (fork and forkable(cmd, kw.get("env"))) or input is not None:
        return subprocess.run(
            cmd, capture_output=capture_output, timeout=timeout, check=check, input=input, **kw
        )
    if capture_output:
        kw["stdout"] = kw["stderr"] = PIPE
    proc = Popen(cmd, **kw)
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        raise
    res = subprocess.CompletedProcess(cmd, proc.returncode, out, err)
    if check:
        res.check_returncode()
    return res
