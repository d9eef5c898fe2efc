"""The Rerun recording written by a child process, beside the rest of the analysis.

Importing Rerun takes 0.4-0.6 s of a one-hour log's analysis and writing its recording
0.5-0.6 s, both on one core while the other idles. :class:`Recorder` forks a child
before the log is read (and before any thread starts). Once the log is read,
:meth:`Recorder.begin` sends it the log: the child imports Rerun
(:mod:`sttlog.report.recording`) and writes the log's part of the recording (the flown
track, the deflection, the logged wind, the speeds) while the parent analyses.
:meth:`Recorder.identified` sends it the identification as soon as it exists, and the
child draws the fits' signals and the flight's own wind while the legs are re-planned.
:meth:`Recorder.submit` sends it the rest of what
:func:`~sttlog.report.recording.save_recording` takes, and the child writes the
re-planning's part (the legs' plans and bands, the mission) and closes the file
(atomically, as in process) while the parent writes the report; :meth:`Recorder.result` waits for it
and raises the child's error, if any, in the parent. What is sent is pickled (protocol
5, the numpy buffers written to the pipe as they are, not copied into the pickle) and
written by a thread, so that the parent goes on at once.

The child is used only where it pays and is safe:

* ``os.fork`` exists (not on Windows) and the process has one thread at the fork (a
  thread holding a lock at the fork would hold it for ever in the child);
* the log is short enough (:data:`MAX_ROWS`): the child holds its own copy of what it is
  sent, so a long log is recorded in process, where the recording reuses the analysis'
  memory (a ten-hour log's peak would otherwise grow by the copy).

Otherwise :meth:`Recorder.start` returns None, or :meth:`Recorder.fits` says no and the
caller records in process: the recording is the same either way.
"""

from __future__ import annotations

import contextlib
import os
import pickle
import struct
import sys
import threading
import traceback
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from sttlog.errors import SttlogError
from sttlog.jit import load_cached

#: Samples of a log (rows of the FlightLog's table) above which the recording is written
#: in process: about 3.3 h at 50 Hz, where the child's copy of the inputs is ~0.1 GB.
MAX_ROWS = 600_000

#: Modules of the compiled kernels the recording calls (the planned paths' sampling).
RECORDING_KERNELS = ("sttlog.planning",)

_HEADER = struct.Struct("<QQ")  # pickle length, number of out-of-band buffers
_LENGTH = struct.Struct("<Q")


class RecorderError(SttlogError):
    """The recording's child process failed without an error of its own (it died)."""


def _write_all(fd: int, data: memoryview | bytes) -> None:
    view = memoryview(data).cast("B")
    while view:
        n = os.write(fd, view)
        view = view[n:]


def _read_exact(fd: int, n: int) -> bytearray | None:
    """``n`` bytes from ``fd``; None at end of file (the other side closed)."""
    buf = bytearray(n)
    view = memoryview(buf)
    got = 0
    while got < n:
        k = os.readv(fd, [view[got:]])
        if k == 0:
            return None
        got += k
    return buf


def _send(fd: int, obj: object) -> None:
    """Pickle ``obj`` to ``fd``: a header, the pickle, then each out-of-band buffer."""
    _write_parts(fd, _parts(obj))


def _parts(obj: object) -> list[memoryview | bytes]:
    """What :func:`_send` writes for ``obj``, in order (the buffers not copied)."""
    buffers: list[pickle.PickleBuffer] = []
    data = pickle.dumps(obj, protocol=5, buffer_callback=buffers.append)
    parts: list[memoryview | bytes] = [_HEADER.pack(len(data), len(buffers)), data]
    for b in buffers:
        raw = b.raw()
        parts += [_LENGTH.pack(raw.nbytes), raw]
    return parts


def _write_parts(fd: int, parts: list[memoryview | bytes]) -> None:
    for part in parts:
        _write_all(fd, part)


def _receive(fd: int) -> Any:
    """What :func:`_send` wrote; raises EOFError when the other side closed first."""
    head = _read_exact(fd, _HEADER.size)
    if head is None:
        raise EOFError
    n, k = _HEADER.unpack(head)
    data = _read_exact(fd, n)
    buffers = []
    for _ in range(k):
        size = _read_exact(fd, _LENGTH.size)
        raw = None if size is None else _read_exact(fd, _LENGTH.unpack(size)[0])
        if data is None or raw is None:
            raise EOFError
        buffers.append(raw)
    if data is None:
        raise EOFError
    return pickle.loads(data, buffers=buffers)


def _child(inbox: int, outbox: int) -> None:
    """The child's whole life: wait for the log, import, write the parts of the recording
    as they come, answer, exit."""
    status = 0
    try:
        # the parent's stdio objects hold its unwritten text in their buffers: the child
        # must never flush them (it would print that text twice), so it gets its own;
        # Ctrl-C (the whole process group's) stays a KeyboardInterrupt, which removes the
        # half-written file and ends the child
        sys.stdout = open(os.devnull, "w")
        sys.stderr = open(os.dup(2), "w", buffering=1)
        answer = _record(inbox)
        if answer is not None:
            _send(outbox, answer)
    except BaseException:
        status = 1
    finally:
        os._exit(status)


def _record(inbox: int) -> tuple[str, object] | None:
    """Wait for ("flight", path, options, log) (Recorder.begin), import Rerun, then write
    what comes: optionally ("identification", ident), then ("analysis", kwargs). The
    answer to send, or None when the parent stopped first (the half-written file
    removed)."""
    try:
        _, path, options, log = _receive(inbox)
    except EOFError:
        return None  # nothing to record: the parent stopped or chose to record itself
    try:
        from sttlog.report.recording import RecordingFile
    except BaseException as err:
        return ("error", _portable(err))
    # the compiled path sampling the recording calls, loaded while the analysis runs (in
    # process the analysis has loaded it already)
    load_cached(RECORDING_KERNELS)
    failed: BaseException | None = None
    rec = None
    try:
        try:
            rec = RecordingFile(path, **options)
            rec.log_flight(log)
        except Exception as err:  # the file is removed; the error is the answer
            failed = err
        identified = False
        while True:
            try:
                message = _receive(inbox)
            except EOFError:
                return None  # the parent stopped before the analysis was done
            if message[0] == "identification":
                if failed is None and rec is not None:
                    try:
                        rec.log_identification(log, message[1])
                        identified = True
                    except Exception as err:
                        failed = err
                continue
            kwargs = message[1]
            break
        try:
            if failed is not None:
                raise failed
            assert rec is not None
            ident = kwargs.pop("ident")
            if not identified:
                rec.log_identification(log, ident)
            rec.log_plans(log, **kwargs)
            return ("ok", str(rec.close()))
        except Exception as err:
            return ("error", _portable(err))
    finally:
        if rec is not None:
            # nothing once closed; else the half-written file goes (Ctrl-C too); the
            # folder is the parent's (Recorder.begin made it)
            rec.abort(folder=False)


def _portable(err: BaseException) -> BaseException:
    """``err`` if it survives pickling (sttlog's errors do), else a RecorderError with
    its traceback."""
    try:
        pickle.loads(pickle.dumps(err))
        return err
    except Exception:
        text = "".join(traceback.format_exception(err)).rstrip()
        return RecorderError(f"writing the Rerun recording failed:\n{text}")


class Recorder:
    """A forked child that writes one Rerun recording (module docstring).

    Use :meth:`start` (None where a child cannot be used), then :meth:`begin` once the log
    is read (optional: :meth:`submit` begins if it was not), :meth:`submit` and
    :meth:`result`; or :meth:`close` to let the child go unused. :func:`recorder` does the
    closing in every case.
    """

    def __init__(self, pid: int, to_child: int, from_child: int) -> None:
        self._pid = pid
        self._to_child: int | None = to_child
        self._from_child: int | None = from_child
        self._submitted = False
        self._begun: Path | None = None
        self._made_folder = False
        self._identified = False
        self._sender: threading.Thread | None = None

    @classmethod
    def start(cls) -> Recorder | None:
        """Fork the child; None where that is not possible or not safe (module docstring)."""
        if not hasattr(os, "fork") or threading.active_count() != 1:
            return None
        inbox, to_child = os.pipe()
        from_child, outbox = os.pipe()
        try:
            pid = os.fork()
        except OSError:
            for fd in (inbox, to_child, from_child, outbox):
                os.close(fd)
            return None
        if pid == 0:  # the child
            os.close(to_child)
            os.close(from_child)
            _child(inbox, outbox)  # never returns
        os.close(inbox)
        os.close(outbox)
        return cls(pid, to_child, from_child)

    @staticmethod
    def fits(n_rows: int) -> bool:
        """Whether a log of ``n_rows`` samples is recorded in the child (:data:`MAX_ROWS`)."""
        return n_rows <= MAX_ROWS

    def begin(self, path: str | os.PathLike[str], log: Any, *,
              recording_id: str | None = None, spawn: bool = False,
              connect: str | None = None) -> None:
        """Send the child the log: it opens the recording at ``path`` (a
        :class:`~sttlog.report.recording.RecordingFile`) and writes the log's part while
        the analysis runs. The child waits for this to import Rerun: best once the log is
        read, whose reader keeps both cores busy, while the identification keeps one."""
        if self._to_child is None or self._begun:
            raise RuntimeError("this recorder has been used")
        self._begun = Path(path)
        # the folder is made here, not in the child: only this process knows when no
        # other file will be written into it (recorder() removes it then, if empty)
        self._made_folder = not self._begun.parent.exists()
        self._begun.parent.mkdir(parents=True, exist_ok=True)
        self._send_async(("flight", Path(path), {"recording_id": recording_id,
                                                   "spawn": spawn, "connect": connect}, log))

    def identified(self, ident: Any) -> None:
        """Send the child the identification (``analyze``'s ``identified``): it draws the
        fits' signals and the flight's own wind while the legs are re-planned. Nothing
        before :meth:`begin`."""
        if self._begun is None or self._to_child is None or self._submitted:
            return
        self._identified = True
        self._send_async(("identification", ident))

    def submit(self, path: str | os.PathLike[str], log: Any, results: Any, ident: Any = None,
               *, recording_id: str | None = None, spawn: bool = False,
               connect: str | None = None, waypoints: Any = None, uncertainty: Any = None,
               mission: Any = None) -> None:
        """Send the child the analysis (``save_recording``'s arguments): it writes the rest
        of the recording and closes it; :meth:`result` waits for it. Begins first if
        :meth:`begin` was not called."""
        if self._begun is None:
            self.begin(path, log, recording_id=recording_id, spawn=spawn, connect=connect)
        elif self._begun != Path(path):
            raise ValueError(f"this recorder began {self._begun}, not {path}")
        if self._to_child is None or self._submitted:
            raise RuntimeError("this recorder has been used")
        self._submitted = True
        if self._identified:
            ident = None  # the child has it (identified): not sent twice
        self._send_async(("analysis", {"results": results, "ident": ident,
                                        "waypoints": waypoints, "uncertainty": uncertainty,
                                        "mission": mission}), last=True)

    def _send_async(self, obj: object, last: bool = False) -> None:
        # pickled here (milliseconds: the arrays are not copied), written by a thread: the
        # pipe takes ~0.1 s for a one-hour log's 60 MB, in system calls that release the
        # GIL, while this thread goes on
        self._join_sender()
        parts = _parts(obj)
        self._sender = threading.Thread(target=self._send_parts, args=(parts, last),
                                        name="sttlog-recorder-send", daemon=True)
        self._sender.start()

    def _send_parts(self, parts: list[memoryview | bytes], last: bool) -> None:
        fd = self._to_child
        assert fd is not None
        try:
            _write_parts(fd, parts)
        except OSError:
            pass  # the child died (broken pipe): result() says so
        finally:
            if last:
                os.close(fd)
                self._to_child = None

    def result(self) -> Path:
        """Wait for the recording; its path, or the child's error raised here."""
        if not self._submitted or self._from_child is None:
            raise RuntimeError("nothing was submitted to this recorder")
        self._join_sender()
        try:
            answer = _receive(self._from_child)
        except EOFError:
            answer = None
        finally:
            os.close(self._from_child)
            self._from_child = None
        status = self._reap()
        if answer is None:
            raise RecorderError(
                f"the process writing the Rerun recording ended without a result "
                f"({_describe(status)}); the other outputs were written; run again, or "
                "without the recording", setting="recording")
        kind, value = answer
        if kind == "error":
            assert isinstance(value, BaseException)
            raise value
        return Path(str(value))

    def discard(self) -> None:
        """:meth:`close`, and remove the folder :meth:`begin` made if nothing is in it (the
        analysis failed: no other file will be written)."""
        self.close()
        if self._made_folder and self._begun is not None:
            with contextlib.suppress(OSError):
                self._begun.parent.rmdir()  # only if empty

    def _join_sender(self) -> None:
        if self._sender is not None:
            self._sender.join()
            self._sender = None

    def close(self) -> None:
        """Let the child go (it exits when its input closes, removing a recording begun
        and not submitted) and reap it."""
        self._join_sender()
        for name in ("_to_child", "_from_child"):
            fd = getattr(self, name)
            if fd is not None:
                os.close(fd)
                setattr(self, name, None)
        if self._pid:
            self._reap()

    def _reap(self) -> int:
        pid, self._pid = self._pid, 0
        if not pid:
            return 0
        while True:
            try:
                return os.waitpid(pid, 0)[1]
            except InterruptedError:
                continue
            except ChildProcessError:
                return 0


def _describe(status: int) -> str:
    if os.WIFSIGNALED(status):
        return f"killed by signal {os.WTERMSIG(status)}"
    return f"exit status {os.waitstatus_to_exitcode(status)}"


@contextlib.contextmanager
def recorder(enabled: bool = True) -> Iterator[Recorder | None]:
    """A :class:`Recorder` for a block (None when ``enabled`` is false or a child cannot
    be used), closed and reaped when the block ends, whatever happens in it; when the block
    fails, the folder :meth:`Recorder.begin` made goes too, if nothing was written in it."""
    rec = Recorder.start() if enabled else None
    try:
        yield rec
    except BaseException:
        if rec is not None:
            rec.discard()
        raise
    finally:
        if rec is not None:
            rec.close()
