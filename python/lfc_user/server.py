"""Serving the user service of a run over iceoryx2 (docs/USER_PROTOCOL.md, section 2).

A :class:`UserServer` opens the run's three services (the orchestrator creates them before it
starts the user), creates its listener, notifier and server port in the order the orchestrator
waits for, and answers every request with exactly one response: HELLO and SHUTDOWN itself,
CORRECT and SCORE through the functions it was given. A request it cannot read gets an error
response and the server goes on; so does an exception raised by a user function.
"""

from __future__ import annotations

import argparse
import ctypes
import math
import os
import signal
import sys
import time
import traceback
from array import array
from dataclasses import dataclass
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple

from . import protocol as p
from .protocol import Correct, Kind, Layout, PayloadReader, RequestError, Score, Status

PRIMITIVES = 7
"""Motion primitives of the paper's set: the length of ``u``."""
SERVE_TICK_S = 0.2
"""Longest wait between checks of the parent, the stop flag and dead peers."""
SHUTDOWN_LINGER_S = 1.0
"""How long the server keeps its port after answering SHUTDOWN, for the client to read it."""


@dataclass(frozen=True)
class Task:
    """A task: ``start`` and ``goal`` vertex ids; ``iteration`` is the iteration ``k`` of the
    CORRECT request that presents it (0 in SCORE)."""

    start: int
    goal: int
    iteration: int = 0


@dataclass(frozen=True)
class Weights:
    """The weights a presented path was planned with: ``w`` one per cell (``row * W + col``),
    ``u`` one per motion primitive (7). Copies, safe to keep."""

    w: "array[float]"
    u: "array[float]"


CorrectFn = Callable[[Task, "array[int]", Weights], Optional[Sequence[int]]]
"""``correct(task, presented, weights) -> corrected path or None (accept)``."""
ScoreFn = Callable[[List[Task], List["array[int]"]], Sequence[float]]
"""``score(tasks, paths) -> relative errors C(P) / C(P*) - 1, one per task``."""


def add_user_arguments(parser: argparse.ArgumentParser) -> None:
    """Add ``--run-id --map --downsample --seed --lattice`` (appended by the orchestrator) to
    ``parser``; load the lattice with ``lfc_user.lattice.Lattice.load(args.lattice)``."""
    parser.add_argument("--run-id", required=True, help="the run id (names the services)")
    parser.add_argument("--map", required=True, help="the run's map as the orchestrator was given it (informational)")
    parser.add_argument("--downsample", type=int, required=True, help="cost cells of N x N pixels (informational)")
    parser.add_argument("--seed", type=int, required=True, help="the trial's seed")
    parser.add_argument("--lattice", required=True, help="the run's lattice file (JSON, docs/USER_PROTOCOL.md)")


def _iox() -> Any:
    try:
        import iceoryx2  # noqa: PLC0415 (imported late so the protocol module needs no iceoryx2)
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise SystemExit(
            f"lfc_user: cannot import iceoryx2 ({e}); install the package with "
            "`pip install ./python` (it pins iceoryx2==0.10.0)"
        ) from None
    return iceoryx2


def _attr(obj: Any, name: str) -> Any:
    """A property of the bindings that may also be a method."""
    value = getattr(obj, name)
    return value() if callable(value) else value


class ServeError(RuntimeError):
    """The user service could not be opened: the message names the service and the step."""


def check_run_id(run_id: str) -> None:
    """Raise ``ValueError`` unless ``run_id`` is 1-24 characters of ``[A-Za-z0-9_-]``."""
    ok = 1 <= len(run_id) <= 24 and all(c.isascii() and (c.isalnum() or c in "_-") for c in run_id)
    if not ok:
        raise ValueError(
            f"--run-id {run_id!r}: expected 1 to 24 characters of A-Z, a-z, 0-9, _ and -"
        )


class Responder:
    """The answers of a user, without the transport: ``correct`` answers CORRECT, ``score``
    SCORE (without it, SCORE gets ``UNSUPPORTED``: a user without a hidden truth), HELLO and
    SHUTDOWN are answered here. ``cells`` and ``vertices``, when given, let it check the size
    of ``w`` and the range of vertex ids before the functions see them."""

    def __init__(
        self,
        correct: CorrectFn,
        score: Optional[ScoreFn] = None,
        *,
        info: str = "lfc_user (python)",
        cells: Optional[int] = None,
        vertices: Optional[int] = None,
    ) -> None:
        self.correct_fn = correct
        self.score_fn = score
        self.info = info
        self.cells = cells
        self.vertices = vertices

    def respond(self, header: p.RequestHeader, address: int, words: int) -> Tuple[p.ResponseHeader, Layout]:
        """The response to ``header`` whose payload of ``words`` words lies at ``address``."""
        response = p.ResponseHeader(
            version=p.PROTOCOL_VERSION, kind=header.kind, sequence=header.sequence
        )
        layout = Layout()
        try:
            if header.version != p.PROTOCOL_VERSION:
                raise RequestError(
                    Status.BAD_VERSION,
                    f"protocol version {header.version}, this user speaks {p.PROTOCOL_VERSION}",
                )
            reader = PayloadReader(address, words, header.sections)
            if header.kind == Kind.HELLO:
                response.scalars[0] = float(p.PROTOCOL_VERSION)
                response.scalars[1] = float(os.getpid())
                response.set_message(self.info)
            elif header.kind == Kind.SHUTDOWN:
                pass
            elif header.kind == Kind.CORRECT:
                started = time.perf_counter()
                flags = self._correct(header, reader, layout)
                response.flags = flags
                response.scalars[0] = (time.perf_counter() - started) * 1e3
            elif header.kind == Kind.SCORE:
                started = time.perf_counter()
                self._score(reader, layout)
                response.scalars[0] = (time.perf_counter() - started) * 1e3
            else:
                raise RequestError(
                    Status.UNKNOWN_KIND, f"request kind {header.kind}: a user answers 1, 30, 31, 99"
                )
        except RequestError as e:
            return error_response(header, e.status, e.message), Layout()
        except Exception as e:  # a fault of the user's function: answer it, keep serving
            traceback.print_exc(file=sys.stderr)
            return error_response(header, Status.FAILED, f"{type(e).__name__}: {e}"), Layout()
        return response, layout

    def _check_vertices(self, values: "array[int]", slot: str) -> None:
        if self.vertices is None:
            return
        for i, v in enumerate(values):
            if v >= self.vertices:
                raise RequestError(
                    Status.OUT_OF_RANGE,
                    f"slot {slot}: vertex {v} at position {i} is not one of the lattice's "
                    f"{self.vertices} vertices",
                )

    def _correct(self, header: p.RequestHeader, reader: PayloadReader, layout: Layout) -> int:
        k = header.scalars[0]
        if not (0 <= k <= 2.0**53 and float(k).is_integer()):
            raise RequestError(
                Status.INVALID_VALUE, f"scalars[0] = {k}: the iteration must be a whole number from 0 to 2^53"
            )
        task = reader.u32_exact(Correct.TASK, 2, "TASK")
        presented = reader.u32(Correct.PATH)
        if len(presented) == 0:
            raise RequestError(Status.INVALID_VALUE, "slot 1 (PATH) is empty: expected a path")
        w = reader.f64(Correct.W)
        if self.cells is not None and len(w) != self.cells:
            raise RequestError(
                Status.MALFORMED, f"slot 2 (W) has {len(w)} weights, expected {self.cells} (one per cell)"
            )
        u = reader.f64_exact(Correct.U, PRIMITIVES, "U")
        for slot, values in (("2 (W)", w), ("3 (U)", u)):
            bad = next((x for x in values if not (x >= 0.0 and x != float("inf"))), None)
            if bad is not None:
                raise RequestError(
                    Status.INVALID_VALUE, f"slot {slot}: weight {bad} is not finite and >= 0"
                )
        self._check_vertices(task, "0 (TASK)")
        self._check_vertices(presented, "1 (PATH)")
        answer = self.correct_fn(Task(task[0], task[1], int(k)), presented, Weights(w, u))
        if answer is None:
            return Correct.ACCEPT
        if isinstance(answer, (str, bytes)):
            raise TypeError(f"correct() returned {type(answer).__name__}: expected vertex ids or None")
        layout.u32(Correct.CORRECTION, list(answer))
        return Correct.CORRECTED

    def _score(self, reader: PayloadReader, layout: Layout) -> None:
        if self.score_fn is None:
            raise p.unsupported("this user has no hidden truth to score paths with")
        tasks = reader.u32(Score.TASKS)
        if len(tasks) % 2:
            raise RequestError(Status.MALFORMED, f"slot 0 (TASKS) has {len(tasks)} elements, expected 2 per task")
        n = len(tasks) // 2
        offsets = reader.u32_exact(Score.PATH_OFFSETS, n + 1, "PATH_OFFSETS")
        vertices = reader.u32(Score.VERTICES)
        if offsets[0] != 0 or offsets[n] != len(vertices) or any(
            offsets[i] > offsets[i + 1] for i in range(n)
        ):
            raise RequestError(
                Status.MALFORMED,
                f"slot 1 (PATH_OFFSETS) must start at 0, never decrease and end at {len(vertices)}",
            )
        self._check_vertices(tasks, "0 (TASKS)")
        self._check_vertices(vertices, "2 (VERTICES)")
        task_list = [Task(tasks[2 * i], tasks[2 * i + 1]) for i in range(n)]
        paths = [vertices[offsets[i] : offsets[i + 1]] for i in range(n)]
        errors = [float(e) for e in self.score_fn(task_list, paths)]
        if len(errors) != n:
            raise ValueError(f"score() returned {len(errors)} errors for {n} tasks")
        bad = next((i for i, e in enumerate(errors) if not math.isfinite(e)), None)
        if bad is not None:
            raise ValueError(f"score() returned {errors[bad]} for task {bad}: expected a finite relative error")
        layout.f64(Score.ERRORS, [0.0 if e <= 1e-9 else e for e in errors])



def error_response(request: p.RequestHeader, status: int, message: str) -> p.ResponseHeader:
    """The error response to ``request`` (logged on stderr, but for UNSUPPORTED): its kind and sequence,
    ``status`` and the message, nothing else."""
    if not (isinstance(status, int) and 0 < status < 2**32):
        # OK would read as an accept, and a status must be a u32: a misused RequestError
        # (or a bug) is answered FAILED, as the Rust server does.
        message = f"{message} (status {status!r} is not an error code)"
        status = Status.FAILED
    header = p.ResponseHeader(
        version=p.PROTOCOL_VERSION, kind=request.kind, sequence=request.sequence, status=status
    )
    header.set_message(str(message))
    if status != Status.UNSUPPORTED:  # expected of a user without a hidden truth: not news
        print(
            f"lfc_user: request {request.sequence} (kind {request.kind}): {Status.name(status)}: {message}",
            file=sys.stderr,
        )
    return header


class UserServer:
    """The user service of one run, served by Python functions.

    ``correct`` answers CORRECT; ``score`` answers SCORE (without it, SCORE gets
    ``UNSUPPORTED``), through a :class:`Responder` (which also takes ``info``, ``cells`` and
    ``vertices``). Use it as a context manager, or call :meth:`close`, so that no shared-memory
    files stay behind.
    """

    def __init__(
        self,
        run_id: str,
        correct: CorrectFn,
        score: Optional[ScoreFn] = None,
        *,
        info: str = "lfc_user (python)",
        cells: Optional[int] = None,
        vertices: Optional[int] = None,
    ) -> None:
        check_run_id(run_id)
        self.run_id = run_id
        self.responder = Responder(correct, score, info=info, cells=cells, vertices=vertices)
        self._stop = False
        self._iox2 = _iox()
        # iceoryx2's ports, services and node (the bindings are untyped).
        self._server: Any = None
        self._notifier: Any = None
        self._listener: Any = None
        self._step = "create the node"
        try:
            self._open()
        except Exception as e:  # iceoryx2's errors: name the service and the step
            self.close()
            raise ServeError(f"lfc/{run_id}/user: cannot {self._step}: {type(e).__name__}: {e}") from None

    def _open(self) -> None:
        iox2, run_id = self._iox2, self.run_id
        self._step = "create the node"
        cfg = iox2.config.default()
        cfg.global_cfg.prefix = iox2.FileName.new(f"lfc.{run_id}.")
        rr_defaults = cfg.defaults.request_response
        rr_defaults.server_expired_connection_buffer = 2
        rr_defaults.client_expired_connection_buffer = 2
        self._node = (
            iox2.NodeBuilder.new()
            .config(cfg)
            .signal_handling_mode(iox2.SignalHandlingMode.Disabled)
            .name(iox2.NodeName.new("lfc-user-python"))
            .create(iox2.ServiceType.Ipc)
        )
        base = f"lfc/{run_id}/user"
        u64 = iox2.Slice[ctypes.c_uint64]
        self._step = "open the request-response service (are the types those of docs/USER_PROTOCOL.md?)"
        self._rr = (
            self._node.service_builder(iox2.ServiceName.new(base))
            .request_response(u64, u64)
            .request_header(p.RequestHeader)
            .response_header(p.ResponseHeader)
            .max_servers(1)
            .max_clients(1)
            .max_nodes(p.MAX_NODES)
            .max_active_requests_per_client(1)
            .max_loaned_requests(1)
            .max_response_buffer_size(1)
            .max_borrowed_responses_per_pending_response(1)
            .enable_fire_and_forget_requests(False)
            .open_or_create()
        )
        self._step = "open the event services"
        self._req = self._event(f"{base}/req")
        self._resp = self._event(f"{base}/resp")
        # In this order: a visible server implies its listener (the orchestrator waits for both).
        self._step = "create the listener, notifier and server port (is another user serving this run?)"
        self._listener = self._req.listener_builder().create()
        self._notifier = (
            self._resp.notifier_builder().default_event_id(iox2.EventId.new(p.EVENT_DATA)).create()
        )
        self._server = (
            self._rr.server_builder()
            .initial_max_slice_len(p.INITIAL_SLICE_WORDS)
            .allocation_strategy(iox2.AllocationStrategy.PowerOfTwo)
            .max_loaned_responses_per_request(1)
            .create()
        )

    def _event(self, name: str) -> Any:
        iox2 = self._iox2
        return (
            self._node.service_builder(iox2.ServiceName.new(name))
            .event()
            .max_listeners(2)
            .max_notifiers(2)
            .max_nodes(p.MAX_NODES)
            .event_id_max_value(p.EVENT_ID_MAX)
            .notifier_dropped_event(iox2.EventId.new(p.EVENT_DROPPED))
            .notifier_dead_event(iox2.EventId.new(p.EVENT_DEAD))
            .open_or_create()
        )

    def __enter__(self) -> "UserServer":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def stop(self) -> None:
        """Ask :meth:`serve` to return (safe from a signal handler)."""
        self._stop = True

    def serve(self, parent_pid: Optional[int] = None) -> str:
        """Serve until SHUTDOWN, :meth:`stop`, the client's death or the parent's: when the
        process's own parent changes (it died) or the process ``parent_pid`` (by default
        ``$LFC_PARENT_PID``, the orchestrator) no longer exists, so that a user started through
        a wrapper (a shell script, ``conda run``) still serves. Returns why it stopped:
        ``shutdown``, ``stopped``, ``client-died`` or ``parent-gone``."""
        if parent_pid is None and os.environ.get("LFC_PARENT_PID", "").isdigit():
            parent_pid = int(os.environ["LFC_PARENT_PID"])
        own_parent = os.getppid()
        poll_s = _poll_window()
        tick = self._iox2.Duration.from_millis(int(SERVE_TICK_S * 1000))
        while True:
            if self._answer_all():
                return "shutdown"
            if self._stop:
                return "stopped"
            if os.getppid() != own_parent or (parent_pid is not None and not _alive(parent_pid)):
                return "parent-gone"
            polled = time.monotonic()
            pending = False
            while time.monotonic() - polled < poll_s:
                if _attr(self._server, "has_requests"):
                    pending = True
                    break
                os.sched_yield()
            if pending:
                continue
            dead = False
            try:
                for activation in self._listener.timed_wait(tick):
                    if _attr(activation.id, "as_value") == p.EVENT_DEAD:
                        dead = True
            except self._iox2.ListenerWaitError:
                pass  # interrupted (a signal): look at the stop flag and go on
            # iceoryx2's dead-node cleanup delivers EVENT_DEAD for a client that died.
            self._req.try_cleanup_dead_nodes()
            if dead:
                if self._answer_all():
                    return "shutdown"
                return "client-died"

    def close(self) -> None:
        """Release every port, the services and the node (their shared-memory files go)."""
        for name in ("_server", "_notifier", "_listener"):
            port = getattr(self, name, None)
            if port is not None:
                port.delete()
                setattr(self, name, None)
        for name in ("_rr", "_req", "_resp", "_node"):
            if hasattr(self, name):
                setattr(self, name, None)

    # -- answering -------------------------------------------------------------------------

    def _answer_all(self) -> bool:
        """Answer every queued request; True after SHUTDOWN."""
        while True:
            active = self._server.receive()
            if active is None:
                return False
            shutdown = False
            try:
                header = p.RequestHeader.from_buffer_copy(active.user_header().contents)
                shutdown = header.kind == Kind.SHUTDOWN and header.version == p.PROTOCOL_VERSION
                self._answer(active, header)
                self._notifier.notify()
                if shutdown:
                    # The client drops the responses of a port that is gone before it read
                    # them: keep the port until it took the answer.
                    start = time.monotonic()
                    while _attr(active, "is_connected") and time.monotonic() - start < SHUTDOWN_LINGER_S:
                        time.sleep(0.001)
            finally:
                active.delete()
            if shutdown:
                return True

    def _answer(self, active: Any, header: p.RequestHeader) -> None:
        words = int(_attr(active, "header").number_of_elements)
        response, layout = self.responder.respond(header, int(_attr(active, "payload_ptr")), words)
        self._send(active, response, layout)

    def _send(self, active: Any, header: p.ResponseHeader, layout: Layout) -> None:
        loan = active.loan_slice_uninit(layout.words())
        layout.write(int(_attr(loan, "payload_ptr")), header)
        ctypes.memmove(int(_attr(loan, "user_header_ptr")), ctypes.addressof(header), ctypes.sizeof(header))
        loan.assume_init().send()



def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # it exists, owned by someone else
        return True
    return True


def _poll_window() -> float:
    raw = os.environ.get("LFC_POLL_MS", "").strip()
    return (int(raw) if raw.isdigit() else 10) / 1000.0


def serve(
    run_id: str,
    correct: CorrectFn,
    score: Optional[ScoreFn] = None,
    *,
    info: str = "lfc_user (python)",
    cells: Optional[int] = None,
    vertices: Optional[int] = None,
) -> str:
    """Serve the user service of ``run_id`` until SHUTDOWN (or SIGTERM / SIGINT, the client's
    death, the parent's death), then release everything. Returns why it stopped."""
    server = UserServer(run_id, correct, score, info=info, cells=cells, vertices=vertices)
    previous: Dict[signal.Signals, Any] = {}
    try:
        for sig in (signal.SIGTERM, signal.SIGINT):
            try:
                previous[sig] = signal.signal(sig, lambda *_: server.stop())
            except ValueError:  # not the main thread: the caller handles signals
                pass
        return server.serve()
    finally:
        server.close()  # before the old handlers return: a signal now only sets the flag
        for old_sig, handler in previous.items():
            signal.signal(old_sig, handler)
