"""A strategy run in a child process, so that Ctrl-C and a time limit always end it.

IPOPT only looks at a stop request between iterations; one factorization (or a CasADi call)
can take minutes. `run_isolated` forks a child that runs the strategy and sends back its
result; the parent keeps SIGINT and SIGTERM to itself. On Ctrl-C, SIGTERM or at the time limit
the parent asks the child to stop (shared memory, seen by every Solver's iteration callback and
by a design search between simulations: the child's strategy then returns the point reached,
as in-process); a child that has not answered `grace_s` seconds later is killed (one that has
seen the request, or has no IPOPT iterate yet, after `wind_up_s`), and the result is built
from the last IPOPT iterate of the full problem, which the child copies into shared memory at
every iteration. The parent's own NLP (the same problem and transcription) turns what comes
back into a `StrategyResult`.

The child also hands each stage its strategy records (`base.running_stages`) to the parent as
the stage ends (a design search of minutes, with the design it found): messages on the same
pipe as the result, each framed by its length. A child that dies before its result leaves
those stages (`IsolatedRun.stages`, `ChildCrashed.stages`), kept in front of its last IPOPT
iterate, or, without one, in a run folder of their own (`report.run_folder.
write_unfinished_folder`).

Used by `codesign solve`; any caller that wants a bounded, interruptible strategy run (a study
engine, say) can call it the same way.
"""

from __future__ import annotations

import dataclasses
import multiprocessing as mp
import os
import pickle
import select
import signal
import sys
import time
import traceback
from collections.abc import Callable, Iterator, Mapping
from contextlib import AbstractContextManager, contextmanager, nullcontext
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import CodesignError, RunFailed
from ..nlp import TranscribedNLP
from ..problem import Problem
from ..solution import Solution
from ..stopping import INTERRUPTED, STOP, TERMINATED, counting_sigint, time_limit_reason
from .base import StrategyResult, interrupted_result, run_strategy

#: seconds a child may take to answer a stop request before it is killed
GRACE_S = 1.5
#: seconds a child that has seen the request (between IPOPT iterations, or in a design search
#: between simulations) may take to send what it has reached
WIND_UP_S = 30.0
#: the same after a SIGTERM (job schedulers send SIGKILL some seconds later: Slurm 30 s)
SIGTERM_WIND_UP_S = 10.0
_POLL_S = 0.05


class ChildFailed(CodesignError):
    """The child process died without a result (killed from outside, out of memory, a crash)."""


class ChildCrashed(RunFailed):
    """The child process ended on its own without a result and without an IPOPT iterate to
    keep (a segmentation fault in IPOPT's linear solver, say): `how` says how it ended,
    `after_s` when, `stages` the stages its strategy had finished (a design search's, say)."""

    def __init__(self, how: str, after_s: float, stages: list[dict] | None = None) -> None:
        super().__init__(f"the solve's process {how} after {after_s:.1f} s")
        self.how, self.after_s, self.stages = how, after_s, list(stages or [])


#: what a signal that ends a process on its own means, for the one-line report of a crash
_SIGNAL_MEANING = {
    signal.SIGSEGV: "segmentation fault",
    signal.SIGBUS: "bus error",
    signal.SIGABRT: "aborted",
    signal.SIGFPE: "floating-point exception",
    signal.SIGILL: "illegal instruction",
    signal.SIGKILL: "killed: out of memory, or from outside",
}


def exit_description(status: int) -> str:
    """How a process ended, from its `os.waitpid` status, in words ("crashed (SIGSEGV:
    segmentation fault)", "exited with code 1")."""
    if os.WIFSIGNALED(status):
        sig = os.WTERMSIG(status)
        try:
            name = signal.Signals(sig).name
        except ValueError:
            name = f"signal {sig}"
        meaning = _SIGNAL_MEANING.get(sig)
        return f"crashed ({name}: {meaning})" if meaning else f"ended by {name}"
    return f"exited with code {os.WEXITSTATUS(status)}"


@dataclass
class IsolatedRun:
    """What a child run gave: the result (None if it was stopped before any IPOPT iterate),
    IPOPT's iterates as the log shows them, whether the child had to be killed, why the run
    was stopped (None: it ran to its end), and the stages the child's strategy had finished
    when it ended (what is left of a run stopped before any IPOPT iterate: a design
    search's)."""

    result: StrategyResult | None
    iterates: list = field(default_factory=list)
    killed: bool = False
    stopped: str | None = None
    stages: list[dict] = field(default_factory=list)


def result_payload(res: StrategyResult) -> dict:
    """A StrategyResult as plain picklable data: its Solution as `Solution.payload`, with each
    scenario's mesh (a mesh refinement solves on other grids than the caller's NLP); a field
    holding the same Solution (a refinement's record) is sent without it."""
    fields, rebind = {}, []
    for f in dataclasses.fields(res):
        v = getattr(res, f.name)
        if f.name == "solution":
            continue
        if dataclasses.is_dataclass(v) and getattr(v, "solution", None) is res.solution:
            v = dataclasses.replace(v, solution=None)
            rebind.append(f.name)
        fields[f.name] = v
    layouts = res.solution.nlp.layouts
    return {
        "cls": type(res),
        "fields": fields,
        "rebind": rebind,
        "solution": res.solution.payload(),
        "meshes": {lay.scenario.name: lay.scenario.interval_fractions() for lay in layouts},
        # the IPOPT set-up's nonzeros: the caller's summary would otherwise form the
        # Hessian's pattern again (2.3 of the 5.2 s thesis.yaml's run folder took)
        "nonzeros": res.solution.nlp.ipopt_nonzeros,
    }


def result_from_payload(
    nlp: TranscribedNLP, payload: Mapping[str, Any], transcription: Mapping[str, Any] | None = None
) -> StrategyResult:
    """The StrategyResult of `result_payload`, its Solution rebuilt on `nlp` (or, if it was
    solved on other meshes, on `nlp`'s problem on those meshes with `transcription`)."""
    meshes = payload.get("meshes") or {}
    same = all(
        np.array_equal(lay.scenario.interval_fractions(), meshes.get(lay.scenario.name))
        for lay in nlp.layouts
    )
    if not same:
        from ..refine import on_mesh

        nlp = TranscribedNLP(on_mesh(nlp.problem, meshes), **dict(transcription or {}))
    sol = Solution.from_payload(nlp, payload["solution"])
    nlp.ipopt_nonzeros = nlp.ipopt_nonzeros or payload.get("nonzeros")
    fields = dict(payload["fields"])
    for name in payload.get("rebind", ()):
        fields[name] = dataclasses.replace(fields[name], solution=sol)
    return payload["cls"](solution=sol, **fields)


class IterateBuffer:
    """The last IPOPT iterate of one NLP (scaled point, parameters, iteration, objective) in
    shared memory, written by the child at every iteration, read by the parent. Two slots, the
    valid one named last, so a child killed while writing leaves the previous iterate whole."""

    def __init__(self, ctx: Any, nlp: TranscribedNLP) -> None:
        self.nw, self.np_, self.ng = nlp.w.numel(), nlp.P.numel(), nlp.g.numel()
        self.width = 2 + self.nw + self.np_
        self.data = ctx.RawArray("d", 2 * self.width)
        self.valid = ctx.RawValue("i", -1)

    def write(self, nlp: TranscribedNLP, w: np.ndarray, p: np.ndarray | None, it: int, f: float):
        if (nlp.w.numel(), nlp.P.numel(), nlp.g.numel()) != (self.nw, self.np_, self.ng):
            return  # another NLP (an MPC window, say): not a point of the full problem
        slot = 1 - self.valid.value if self.valid.value >= 0 else 0
        a = np.frombuffer(self.data, dtype=float)[slot * self.width : (slot + 1) * self.width]
        a[0], a[1] = it, f
        a[2 : 2 + self.nw] = w
        a[2 + self.nw :] = np.nan if p is None else p
        self.valid.value = slot

    @property
    def empty(self) -> bool:
        """No iterate written yet."""
        return self.valid.value < 0

    def read(self) -> tuple[int, np.ndarray, np.ndarray] | None:
        slot = self.valid.value
        if slot < 0:
            return None
        a = np.frombuffer(self.data, dtype=float)[slot * self.width : (slot + 1) * self.width]
        return int(a[0]), a[2 : 2 + self.nw].copy(), a[2 + self.nw :].copy()


#: bytes of the length in front of each message the child sends
_FRAME = 8


def _send(wfd: int, data: bytes) -> None:
    """One pickled message to the parent: its length, then the pickle (so that the parent can
    tell the messages apart, and one cut short by a kill from a whole one)."""
    view = memoryview(len(data).to_bytes(_FRAME, "little") + data)
    while view:
        view = view[os.write(wfd, view) :]


def _messages(buffer: bytearray) -> Iterator[tuple]:
    """The whole messages at the start of `buffer` (removed from it), in order."""
    while len(buffer) >= _FRAME:
        n = int.from_bytes(buffer[:_FRAME], "little")
        if len(buffer) < _FRAME + n:
            return
        data = bytes(buffer[_FRAME : _FRAME + n])
        del buffer[: _FRAME + n]
        try:
            yield pickle.loads(data)
        except Exception:  # noqa: BLE001 (one that does not unpickle here: as if not sent)
            continue


def _take(received: bytearray, chunk: bytes, on_report: Callable[[Any], None] | None):
    """`chunk` added to what was received; each report it completes passed to `on_report`;
    returns the child's final message if it completes it (else None)."""
    received += chunk
    final = None
    for m in _messages(received):
        if m[0] != "report":
            final = m
        elif on_report is not None:
            on_report(m[1])
    return final


def _child(
    wfd: int,
    stop: Any,
    seen: Any,
    buffer: IterateBuffer,
    limit_s: float | None,
    job: Callable[[], Any],
) -> None:
    """The forked child: run the job, sending each stage a strategy records as it ends
    (("report", stage)) and then what the job gave (("ok", value) or ("error", ...)) into the
    pipe, exit (never returns)."""
    from . import base

    code = 0
    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C
        # SIGTERM to the child alone (or to the whole process group, as a job scheduler
        # sends it): stop at the next iteration and send back the point reached
        signal.signal(signal.SIGTERM, lambda signum, frame: STOP.request(TERMINATED))
        STOP.shared, STOP.seen, STOP.sink, STOP.limit_s = stop, seen, buffer.write, limit_s

        def report(stage: dict) -> None:  # a stage that does not pickle is not sent
            try:
                data = pickle.dumps(("report", stage), protocol=pickle.HIGHEST_PROTOCOL)
            except (pickle.PicklingError, TypeError, AttributeError):
                return
            _send(wfd, data)

        base.STAGE_SINK = report
        try:
            out: tuple = ("ok", job())
        except BaseException as e:  # noqa: BLE001 (everything goes back to the parent)
            out = ("error", e, traceback.format_exc())
        base.STAGE_SINK = None
        try:
            data = pickle.dumps(out, protocol=pickle.HIGHEST_PROTOCOL)
        except Exception:  # an exception that does not pickle: its text, as a bug
            text = out[-1] if out[0] == "error" else traceback.format_exc()
            data = pickle.dumps(("error", None, text))
        _send(wfd, data)
        os.close(wfd)
    except BaseException:  # noqa: BLE001 (the parent sees a child without a result)
        code = 1
    finally:
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except Exception:  # noqa: BLE001
                pass
        os._exit(code)


def run_in_child(
    job: Callable[[], Any],
    nlp: TranscribedNLP,
    time_limit_s: float | None = None,
    grace_s: float = GRACE_S,
    meanwhile: Callable[[], AbstractContextManager] | None = None,
    wind_up_s: float = WIND_UP_S,
    on_report: Callable[[Any], None] | None = None,
) -> tuple[tuple | None, tuple | None, str | None, str | None]:
    """Run `job()` in a forked child; returns (the child's message or None if it was killed or
    died, the last iterate of `nlp`'s size or None, the stop reason or None, how the child
    ended when it died on its own without a message (a crash: `exit_description`) or None).
    `meanwhile()`: a context the parent holds while the child runs (entered after the fork, so
    that no thread of the parent is forked). A child that does not answer a stop request
    within `grace_s` is killed; one that has seen it (`STOP.check` in the child), or has sent
    no IPOPT iterate yet (a kill would leave nothing), within `wind_up_s` (10 s at most after
    a SIGTERM); a second Ctrl-C or SIGTERM kills it at once. A plain `os.fork`, not
    multiprocessing: it also works from a daemonic process (a worker of a pool, of a study
    engine). `on_report(stage)`: called here with each stage the child's strategy records, as
    it is recorded (`base.STAGE_SINK`): what a child that dies before its result has done.

    The message is ("ok", value) or ("error", exception or None, traceback text)."""
    ctx = mp.get_context("fork")  # shared memory that a fork shares
    stop, seen = ctx.RawValue("i", 0), ctx.RawValue("i", 0)
    buffer = IterateBuffer(ctx, nlp)
    deadline = None if time_limit_s is None else time.monotonic() + float(time_limit_s)
    reason, asked_at, received, ended, message = None, None, bytearray(), False, None
    with counting_sigint(sigterm=True) as sigint:
        sys.stdout.flush()
        sys.stderr.flush()
        rfd, wfd = os.pipe()
        pid = os.fork()
        if pid == 0:
            os.close(rfd)
            _child(wfd, stop, seen, buffer, time_limit_s, job)
        os.close(wfd)
        try:
            with (meanwhile or nullcontext)():
                while True:
                    if select.select([rfd], [], [], _POLL_S)[0]:
                        chunk = os.read(rfd, 1 << 20)
                        if not chunk:  # the child closed the pipe: it sent all it will send
                            ended = True
                            break
                        message = _take(received, chunk, on_report) or message
                        continue
                    now = time.monotonic()
                    if reason is None and sigint.terminated:
                        reason, stop.value, asked_at = TERMINATED, 3, now
                    elif reason is None and sigint.count:
                        reason, stop.value, asked_at = INTERRUPTED, 1, now
                    elif reason is None and deadline is not None and now >= deadline:
                        reason, stop.value, asked_at = time_limit_reason(time_limit_s), 2, now
                    if asked_at is not None:
                        if sigint.count + sigint.terminated > 1:
                            break  # asked twice: at once
                        # a child that has seen the request, or has no IPOPT iterate a kill
                        # would keep (a design search, a set-up), is given time to wind up
                        patient = seen.value or buffer.empty
                        wait = wind_up_s if patient else grace_s
                        if reason == TERMINATED:  # a scheduler's SIGKILL follows
                            wait = min(wait, SIGTERM_WIND_UP_S)
                        if now - asked_at > max(wait, grace_s):
                            break  # stuck (inside a factorization, say): killed below
            if not ended:
                os.kill(pid, signal.SIGKILL)
            _, status = os.waitpid(pid, 0)
            while not ended and select.select([rfd], [], [], 0)[0]:  # what it wrote before
                chunk = os.read(rfd, 1 << 20)
                ended = not chunk
                message = _take(received, chunk, on_report) or message
            if reason is None and sigint.terminated:  # came as the child sent its result
                reason = TERMINATED
        except BaseException:  # SIGTERM, say: the child goes too
            try:
                os.kill(pid, signal.SIGKILL)
                os.waitpid(pid, 0)
            except (ChildProcessError, ProcessLookupError):
                pass
            raise
        finally:
            os.close(rfd)
    died = exit_description(status) if message is None and reason is None else None
    return message, buffer.read(), reason, died


def run_isolated(
    name: str,
    problem: Problem,
    transcription: Mapping[str, Any] | None = None,
    solver_options: Mapping[str, Any] | None = None,
    time_limit_s: float | None = None,
    *,
    nlp: TranscribedNLP | None = None,
    log_path: str | Path | None = None,
    progress: Any = None,
    grace_s: float = GRACE_S,
    while_solving: Callable[[], None] | None = None,
    **options: Any,
) -> IsolatedRun:
    """`run_strategy(name, problem, ...)` in a child process (see the module text).

    `nlp`: the parent's TranscribedNLP of the problem (built if not given); `log_path`: the
    child writes IPOPT's output there, the parent parses its iterates as they come
    (`report.progress`), shown on `progress`. Exceptions of the child (bad input, a bug) are
    raised here; a child that crashed (ended on its own without a result) gives its last IPOPT
    iterate marked with how it ended, or raises ChildCrashed if it had none.
    `while_solving()`: the caller's work that needs no result, done here once the child runs
    (on another core: `codesign solve` imports matplotlib meanwhile, 0.56 s)."""
    from ..report.progress import follow_log, stdout_to

    transcription = dict(transcription or {})
    nlp = nlp or TranscribedNLP(problem, **transcription)
    t0 = time.perf_counter()

    def job() -> dict:
        with stdout_to(log_path) if log_path is not None else nullcontext():
            res = run_strategy(
                name, problem, transcription, solver_options, time_limit_s, **options
            )
        return result_payload(res)

    iterates: list = []

    @contextmanager
    def meanwhile() -> Iterator[None]:
        following = follow_log(log_path, progress) if log_path is not None else nullcontext([])
        with following as its:
            if while_solving is not None:
                while_solving()
            yield
        iterates.extend(its)

    if log_path is not None:
        Path(log_path).write_text("", encoding="utf-8")
    stages: list[dict] = []  # what the child's strategy finished, as it finished it
    message, last, reason, died = run_in_child(
        job,
        nlp,
        time_limit_s,
        grace_s,
        meanwhile,
        on_report=stages.append,
    )
    if message is not None and message[0] == "ok":
        res = result_from_payload(nlp, message[1], transcription)
        if res.interrupted and reason is None:  # the child alone was sent SIGTERM
            reason = res.solution.status
        return IsolatedRun(res, iterates, False, reason if res.interrupted else None, stages)
    if message is not None:
        _, error, text = message
        if isinstance(error, BaseException) and not isinstance(error, KeyboardInterrupt):
            if hasattr(error, "add_note"):  # Python >= 3.11: the child's traceback with it
                error.add_note("in the strategy's process:\n" + text)
            raise error
        raise ChildFailed(f"the strategy failed in its process:\n{text}")
    if died is not None and last is None:
        raise ChildCrashed(died, time.perf_counter() - t0, stages)
    if last is None:
        return IsolatedRun(None, iterates, True, reason, stages)
    if died is not None:  # a crash after IPOPT iterated: its last iterate, marked
        reason = f"{died} after {time.perf_counter() - t0:.1f} s"
    it, w, p = last
    sol = Solution(
        nlp,
        w,
        {"return_status": reason, "success": False, "iter_count": it},
        p if np.all(np.isfinite(p)) else nlp.parameter_vector(),
        nlp.lbw,
        nlp.ubw,
        nlp.lbg,
        nlp.ubg,
        lam_x=np.zeros(w.size),
        lam_g=np.zeros(nlp.g.numel()),
        time_build_s=nlp.time_build_s,
        time_solve_s=time.perf_counter() - t0,
        interrupted=True,
    )
    res = interrupted_result(name, sol, reason, stages)
    res.stages[-1]["stage"] = (
        "crashed (its last IPOPT iterate)"
        if died is not None
        else "stopped (the solve did not answer; its last iterate)"
    )
    res.time_s = time.perf_counter() - t0
    return IsolatedRun(res, iterates, died is None, reason, stages)
