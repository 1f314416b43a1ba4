"""The predictor in a process of its own: :class:`RemotePredictor` in the node, :func:`serve` in
the model process (``python -m dtwm_ros.model_process``).

Why a process. In the node the model thread shared one interpreter lock with rclpy's executor.
Each of the thousands of short torch ops a prediction issues gives the lock up and waits to take
it back, so under a 30 Hz replay a 0.28 s prediction took 0.9-1.2 s, windows queued and were
dropped (``benchmarks/online_latency.py``). In a process of its own the model has a lock to
itself, and the node's process imports no torch at all, so the two together hold about what
the single process did (``benchmarks/node_memory.py`` sums them).

- **Start.** The node's model thread starts the process with ``subprocess`` (not
  ``multiprocessing``: its spawn would import the node's ``__main__``, rclpy included, in the
  model process) in a process group of its own, so a Ctrl-C at the terminal reaches the node
  alone and the node decides when the model goes. The two talk over a socket pair with
  ``multiprocessing.connection`` framing, arrays out of band (:func:`send`); a second socket pair carries cancellations.
- **Loading.** The first message names a ``module:function`` that returns the predictor
  (:func:`load_predictor` by default; tests load stand-ins) and its keyword arguments. An error
  comes back as the same exception, so the node reports what it reported in-process.
- **Cancelling.** A cancel is one byte on the cancel socket; the model process checks it between
  denoising steps (the sampler's ``cancel.is_set()``), as the in-process predictor checks its
  event.
- **A process that dies** (killed, out of memory) fails the prediction it was running with
  :class:`ModelProcessExited`, which names its exit status; the next prediction starts a new
  process with the same load and the last sampler settings.
- **Ending.** ``close`` asks the process to leave, and kills it if it has not left within
  ``CLOSE_WAIT_S`` (or at once while it still loads). The process is also killed when the
  thread that started it ends (Linux's parent-death signal): the node's model thread, which
  lives as long as the model, so a node that ends without closing (killed, or ``os._exit`` on a
  second Ctrl-C) leaves no model process behind.
"""

from __future__ import annotations

import argparse
import atexit
import contextlib
import ctypes
import importlib
import os
import pickle
import select
import signal
import socket
import struct
import subprocess
import sys
import threading
from dataclasses import dataclass, field
from multiprocessing.connection import Connection
from typing import Any, Callable

from .allocator import model_process_env

DEFAULT_LOADER = "dtwm_ros.model_process:load_predictor"
CLOSE_WAIT_S = 5.0
"""How long ``close`` waits for the model process to leave before it kills it."""
POLL_S = 0.02
"""How often a waiting prediction looks at its cancel flag."""
INFO_ATTRS = ("context_frames", "publish_hw")
"""The predictor's attributes the node reads (``output_hw``, the window's context)."""


def send(conn: Connection, obj) -> None:
    """Pickle ``obj`` (protocol 5) with its arrays' bytes out of band, each sent as it lies in
    memory: a 13-frame 480x640 window crosses in 6-15 ms, where an in-band pickle took 21-37."""
    buffers: list = []
    head = pickle.dumps(obj, protocol=5, buffer_callback=buffers.append)
    raws = [b.raw() for b in buffers]
    conn.send_bytes(pickle.dumps((head, [r.nbytes for r in raws])))
    for raw in raws:
        conn.send_bytes(raw)


def recv(conn: Connection):
    """What :func:`send` sent; arrays land in fresh writable buffers, read straight into them."""
    head, sizes = pickle.loads(conn.recv_bytes())
    buffers = []
    for size in sizes:
        buf = bytearray(size)
        _recv_bytes_into(conn, buf)
        buffers.append(buf)
    return pickle.loads(head, buffers=buffers)


def _recv_bytes_into(conn: Connection, buf: bytearray) -> None:
    """``conn.recv_bytes_into(buf)`` for a message of ``len(buf)`` bytes, read from the socket
    into ``buf`` itself. The library reads into a growing ``io.BytesIO`` and then copies: a
    13-frame window (11.4 MiB at 480x640) was in the model process three times over while it
    arrived (``/proc/<pid>/smaps``, session 25). Same framing (``Connection._send_bytes``)."""
    if not hasattr(os, "readv"):  # not POSIX
        conn.recv_bytes_into(buf)
        return
    fd = conn.fileno()
    size, = struct.unpack("!i", _read_exactly(fd, 4))
    if size == -1:  # over 2 GiB: an 8-byte length follows
        size, = struct.unpack("!Q", _read_exactly(fd, 8))
    if size != len(buf):
        raise OSError(f"model process socket: a message of {size} bytes where {len(buf)} "
                      "were announced")
    _read_into(fd, memoryview(buf))


def _read_exactly(fd: int, n: int) -> bytearray:
    out = bytearray(n)
    _read_into(fd, memoryview(out))
    return out


def _read_into(fd: int, view: memoryview) -> None:
    got = 0
    while got < len(view):
        n = os.readv(fd, [view[got:]])
        if n == 0:
            raise EOFError if got == 0 else OSError("model process socket: end of file "
                                                     "during a message")
        got += n


class ModelProcessExited(RuntimeError):
    """The model process ended while it was wanted; the message names its exit status."""


class RemoteError(RuntimeError):
    """An exception of the model process whose class lives outside the standard library
    (unpickling it here could import torch); ``remote_type`` is that class's name."""

    def __init__(self, message: str, remote_type: str = "RuntimeError"):
        super().__init__(message)
        self.remote_type = remote_type

    def __reduce__(self):
        return RemoteError, (str(self), self.remote_type)


@dataclass
class RemotePrediction:
    """What the node keeps of a ``Prediction`` (``dtwm_model.inference.predictor``)."""

    frames: Any
    """(36, H, W, 3) uint8."""
    timings: dict = field(default_factory=dict)
    """Seconds per stage, measured in the model process."""
    samples: Any = None
    """(S, 36, H, W, 3) uint8, or None for one sample."""
    world_model: str = "full"
    """Which parts predicted."""
    disk_error: str | None = None
    """``Predictor.text.disk_error`` after the prediction (its prompt may have been encoded)."""


class _Text:
    """``Predictor.text`` as far as the node reads it."""

    def __init__(self, disk_error: str | None):
        self.disk_error = disk_error


class RemotePredictor:
    """A predictor served by a model process; see the module docstring.

    ``loader`` (``module:function``) is called there with ``load_kwargs`` and returns the
    predictor. ``env`` adds to the process's environment (its ``PYTHONPATH`` is this process's
    ``sys.path``, so it imports the same code)."""

    takes_seed = True
    """``predict`` takes ``seed=`` (no ``torch.Generator`` crosses the process boundary)."""

    def __init__(self, load_kwargs: dict, loader: str = DEFAULT_LOADER,
                 env: dict[str, str] | None = None, log: Callable[[str], None] | None = None):
        self._loader, self._load_kwargs, self._env = loader, dict(load_kwargs), dict(env or {})
        self._log = log or (lambda line: print(line, file=sys.stderr))
        self._sampler: dict | None = None  # the last settings, re-applied in a new process
        self._lock = threading.Lock()  # one call at a time on the connection
        self.proc: subprocess.Popen | None = None
        self.text, self.context_frames, self.publish_hw = _Text(None), 0, None
        self._ready = False  # a process that has not answered its load is killed on close
        self._closed = False
        self._start()

    # ----------------------------------------------------------------- process
    def _start(self) -> None:
        atexit.register(self.close)  # the interpreter's exit ends the process, loading or not
        ours, theirs = socket.socketpair()
        cancel_ours, cancel_theirs = socket.socketpair()
        env = model_process_env({**os.environ, **self._env,
                                 "PYTHONPATH": os.pathsep.join(p for p in sys.path if p)})
        cmd = [sys.executable, "-m", "dtwm_ros.model_process",
               "--fd", str(theirs.fileno()), "--cancel-fd", str(cancel_theirs.fileno()),
               "--parent", str(os.getpid())]
        try:
            self.proc = subprocess.Popen(cmd, pass_fds=(theirs.fileno(), cancel_theirs.fileno()),
                                         env=env, stdin=subprocess.DEVNULL, process_group=0)
        finally:
            theirs.close()
            cancel_theirs.close()
        self._conn = Connection(ours.detach())
        self._cancel = cancel_ours
        self._ready = self._closed = False
        self._info(self._call("load", self._loader, self._load_kwargs))
        self._ready = True
        if self._sampler is not None:
            self._info(self._call("configure", self._sampler))

    def _info(self, info: dict) -> None:
        self.context_frames = info.get("context_frames", 0)
        self.publish_hw = info.get("publish_hw")
        self.text = _Text(info.get("disk_error"))

    @property
    def pid(self) -> int | None:
        """The model process's id (None before it started)."""
        return None if self.proc is None else self.proc.pid

    def _exited(self, during: str) -> ModelProcessExited:
        """The error for a model process that ended, or whose socket failed, during ``during``."""
        code = None
        if self.proc is not None:
            try:
                code = self.proc.wait(timeout=CLOSE_WAIT_S)
            except subprocess.TimeoutExpired:
                # alive but out of reach: killed, so the next prediction starts a new one
                self.proc.kill()
                self.proc.wait()
                return ModelProcessExited(f"the model process (pid {self.pid}) stopped answering "
                                          f"during {during} and was killed")
        how = (f"was killed by signal {-code}" if code is not None and code < 0
               else f"exited with status {code}")
        return ModelProcessExited(f"the model process (pid {self.pid}) {how} during {during}")

    def _call(self, kind: str, *args, cancel=None):
        """Send one request and wait for its answer; a set ``cancel`` is passed on once."""
        try:
            send(self._conn, (kind, *args))
            cancelled = False
            while not self._conn.poll(POLL_S):
                if cancel is not None and not cancelled and cancel.is_set():
                    self._cancel.send(b"c")
                    cancelled = True
            status, value = recv(self._conn)
        except (EOFError, OSError) as err:
            raise self._exited(kind) from err
        if status == "error":
            raise value
        return value

    # --------------------------------------------------------------- predictor
    def configure(self, **settings) -> "RemotePredictor":
        """``Predictor.configure`` in the model process; a refusal raises here, as it would."""
        with self._lock:
            self._ensure_running()
            self._info(self._call("configure", settings))
            self._sampler = {**(self._sampler or {}), **settings}
        return self

    def predict(self, window, *, seed: int = 0, cancel=None, **kwargs) -> RemotePrediction:
        """``Predictor.predict(window, generator=torch.Generator().manual_seed(seed), ...)`` in
        the model process (the same bytes as in-process)."""
        with self._lock:
            self._ensure_running()
            out = self._call("predict", window, int(seed), kwargs, cancel=cancel)
        self.text = _Text(out.disk_error)
        return out

    def _ensure_running(self) -> None:
        if self.proc is not None and self.proc.poll() is not None:
            gone = self._exited("an idle time")
            self.close()
            self._start()
            self._log(f"{gone}; a new one (pid {self.pid}) serves the model")

    def close(self) -> None:
        """Ask the process to leave; kill it if it does not within ``CLOSE_WAIT_S``."""
        proc = self.proc
        if proc is None or self._closed:
            return
        self._closed = True
        atexit.unregister(self.close)
        try:
            if self._ready:
                self._cancel.send(b"c")  # a running prediction ends at its next step
                send(self._conn, ("close",))
                proc.wait(timeout=CLOSE_WAIT_S)
        except (OSError, ValueError, subprocess.TimeoutExpired):
            pass
        if proc.poll() is None:  # still loading, or not leaving: the model has no state to save
            proc.kill()
            proc.wait()
        self._conn.close()
        self._cancel.close()


# ------------------------------------------------------------------ model process
def load_predictor(path: str | None, device: str = "cpu", threads: int = 0, *,
                   lean: bool = False, **overrides):
    """The node's predictor: ``Predictor.from_checkpoint(path, device, **overrides)`` after
    ``torch.set_num_threads(threads)`` and ``cv2.setNumThreads(threads)`` (0: the libraries'
    defaults). ``lean`` (the model process): a checkpoint without LoRA imports the libraries
    without peft and transformers (``lean_imports.deferred_packages``: 696 -> 646 MiB resident
    after ``benchmarks/node_memory.py``'s replay)."""
    import torch

    if threads > 0:
        torch.set_num_threads(threads)
        # OpenCV's pool too (the motion layer's blurs, dilations, resizes): left at a thread per
        # core it competed with the node's process for the core left to it; in two alternating
        # pairs of online_latency.py the model's stages took 315 / 336 ms against 334 / 374
        import cv2

        cv2.setNumThreads(threads)
    with _deferred_for(path) if lean else contextlib.nullcontext():
        from dtwm_model.inference.predictor import Predictor

    return Predictor.from_checkpoint(path or None, device=device, **overrides)


def _deferred_for(path: str | None):
    """``deferred_packages()`` for a checkpoint without LoRA; nothing deferred for one with it,
    or one whose config cannot be read (``from_checkpoint`` then says why)."""
    from dtwm_model import checkpoint as ckpt
    from dtwm_model.network.lean_imports import deferred_packages

    try:
        dense = ckpt.read_config(path or ckpt.bundled_checkpoint()).model.lora.dense
    except (OSError, ValueError, KeyError, TypeError):
        dense = False
    return deferred_packages() if dense else contextlib.nullcontext()


class _CancelFlag:
    """``is_set()``: a cancel byte has arrived (consumed, so each cancel counts once)."""

    def __init__(self, sock: socket.socket):
        self.sock, self.set_ = sock, False

    def clear(self) -> None:
        while select.select([self.sock], [], [], 0)[0]:
            if not self.sock.recv(64):
                break
        self.set_ = False

    def is_set(self) -> bool:
        if not self.set_ and select.select([self.sock], [], [], 0)[0]:
            self.set_ = True
        return self.set_


def _info(predictor) -> dict:
    text = getattr(predictor, "text", None)
    return {**{a: getattr(predictor, a, None) for a in INFO_ATTRS},
            "disk_error": getattr(text, "disk_error", None)}


def _load(loader: str) -> Callable:
    module, _, name = loader.partition(":")
    return getattr(importlib.import_module(module), name)


def seeding(predictor, seed: int) -> dict:
    """The seed as ``predictor.predict`` takes it: ``seed=`` when it says ``takes_seed`` (a
    model process, a stand-in), else a ``torch.Generator`` (torch imported only then)."""
    if getattr(predictor, "takes_seed", False):
        return {"seed": seed}
    import torch

    return {"generator": torch.Generator().manual_seed(seed)}


def _answer(predictor, cancel: _CancelFlag, kind: str, args: tuple):
    if kind == "configure":
        predictor.configure(**args[0])
        return _info(predictor)
    if kind == "predict":
        window, seed, kwargs = args
        cancel.clear()
        out = predictor.predict(window, cancel=cancel, **seeding(predictor, seed), **kwargs)
        return RemotePrediction(frames=out.frames, timings=dict(out.timings),
                                samples=getattr(out, "samples", None),
                                world_model=getattr(out, "world_model", "full"),
                                disk_error=_info(predictor)["disk_error"])
    raise ValueError(f"unknown request {kind!r}")


PASSED_MODULES = ("builtins", "dtwm_model.inference.cancel")
"""Modules whose exceptions cross as themselves (none of them imports torch)."""


def _error(err: BaseException):
    """The exception itself when its class is in ``PASSED_MODULES`` and it survives a pickle,
    else a :class:`RemoteError` with its message and class name."""
    if type(err).__module__ in PASSED_MODULES:
        try:
            pickle.loads(pickle.dumps(err))
            return err
        except Exception:  # noqa: BLE001 - any exception must reach the node somehow
            pass
    return RemoteError(str(err), type(err).__name__)


def serve(conn: Connection, cancel: _CancelFlag) -> None:
    """Answer requests until ``close`` or the node's end of the socket closes."""
    predictor = None
    while True:
        try:
            kind, *args = recv(conn)
        except (EOFError, OSError):
            return
        if kind == "close":
            return
        try:
            if kind == "load":
                predictor = _load(args[0])(**args[1])
                value = _info(predictor)
            else:
                value = _answer(predictor, cancel, kind, tuple(args))
            reply = ("ok", value)
        except Exception as err:  # noqa: BLE001 - every failure goes back to the node
            reply = ("error", _error(err))
        try:
            send(conn, reply)
        except (OSError, ValueError):
            return
        # let the window and the prediction go before waiting for the next request: held
        # through recv, the 13 camera frames (11.4 MiB at 480x640) and the frames out stayed
        args = value = reply = None


PR_SET_PDEATHSIG = 1


def _die_with_parent(parent: int) -> None:
    """Be killed when the node's thread that started this process ends (Linux), however it
    ends: an ``os._exit`` on a second Ctrl-C runs no ``close``."""
    try:
        ctypes.CDLL("libc.so.6").prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
    except (OSError, AttributeError):
        return  # not Linux: the process leaves at its next read of the closed socket
    if parent and os.getppid() != parent:  # the node was gone before the line above
        os._exit(0)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description="the DTWM predictor's model process (started by the node)")
    p.add_argument("--fd", type=int, required=True, help="socket to the node")
    p.add_argument("--cancel-fd", type=int, required=True, help="socket that carries cancels")
    p.add_argument("--parent", type=int, default=0, help="the node's process id")
    args = p.parse_args(argv)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the node decides when the model goes
    _die_with_parent(args.parent)
    from dtwm_model.network.lean_imports import hide_unused_packages
    from dtwm_ros.allocator import tune_allocator

    # before anything imports the libraries: torchvision and scipy held 68 MiB PSS here
    hide_unused_packages()
    # tuned as the node's process is: untuned, the model process grew +87 MiB over the 60 s
    # replay and +43 over the flood
    tune_allocator()
    serve(Connection(args.fd), _CancelFlag(socket.socket(fileno=args.cancel_fd)))
    return 0


if __name__ == "__main__":
    # run as the imported module, so what it sends names ``dtwm_ros.model_process`` classes
    from dtwm_ros.model_process import main as _main

    sys.exit(_main())
