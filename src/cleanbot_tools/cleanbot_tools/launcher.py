"""Bring up a node graph as child processes, prefix their output with the node name, and stop them together.

Stops every node when the user presses Ctrl-C, when a required node exits, or at an optional time limit: first
SIGINT, and each node gets its own grace period to finish (its `stop_timeout_s` in the graph file, else the
launcher's default) -- a node may be writing its results at exit. A node still running after its grace period
gets SIGTERM, then SIGKILL; that is reported loudly, naming the node, and makes the exit status 1, because its
results may be missing or half-written. A second Ctrl-C while nodes are stopping terminates them at once.

Exit status: 0 when a required node finished with status 0 (the graph's work is done) and every node then stopped
cleanly; 1 when a required node failed, the time limit passed, or a node had to be killed (or failed) while
stopping; 130 on Ctrl-C.
"""
from __future__ import annotations

import os
import queue
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from typing import TextIO

from cleanbot_tools.graph import GraphSpec, NodeSpec

EXIT_DONE, EXIT_FAILED, EXIT_INTERRUPTED = 0, 1, 130


@dataclass
class _Child:
    spec: NodeSpec
    process: subprocess.Popen
    reader: threading.Thread


class GraphLauncher:
    def __init__(self, graph: GraphSpec, out: TextIO = sys.stdout, stop_timeout_s: float = 5.0):
        self._graph = graph
        self._out = out
        self._stop_timeout_s = stop_timeout_s
        self._events: queue.Queue = queue.Queue()
        self._print_lock = threading.Lock()
        self._children: list[_Child] = []

    def run(self, timeout_s: float | None = None) -> int:
        previous = {sig: signal.signal(sig, self._on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
        code = EXIT_FAILED
        try:
            code = self._run(timeout_s)
        finally:
            failures = self._stop_all()
            for sig, handler in previous.items():
                signal.signal(sig, handler)
        if failures:
            self._say(f"ERROR: {'; '.join(failures)}")
            if code == EXIT_DONE:
                self._say("exit status 1: the graph's work may be incomplete")
                code = EXIT_FAILED
        return code

    def _run(self, timeout_s: float | None) -> int:
        if self._graph.description:
            self._say(self._graph.description)
        for spec in self._graph.nodes:
            self._start(spec)
        deadline = None if timeout_s is None else time.monotonic() + timeout_s
        running = {child.spec.name: child for child in self._children}
        while running:
            wait = None if deadline is None else max(0.0, deadline - time.monotonic())
            try:
                kind, name = self._events.get(timeout=wait)
            except queue.Empty:
                self._say(f"time limit of {timeout_s:g} s reached; stopping all nodes")
                return EXIT_FAILED
            if kind == "signal":
                self._say(f"received {name}; stopping all nodes")
                return EXIT_INTERRUPTED
            child = running.pop(name)
            code = child.process.wait()
            if child.spec.required:
                if code == 0:
                    self._say(f"required node '{name}' finished; stopping the graph")
                    return EXIT_DONE
                self._say(f"required node '{name}' exited with status {_describe_status(code)}; stopping the graph")
                return EXIT_FAILED
            self._say(f"node '{name}' exited with status {_describe_status(code)} (not required; the graph goes on)")
        return EXIT_DONE

    def _start(self, spec: NodeSpec) -> None:
        env = {**os.environ, **spec.environment, "PYTHONUNBUFFERED": "1"}
        if not self._out.isatty():
            env.setdefault("RCUTILS_COLORIZED_OUTPUT", "0")
        # A session of its own per node: a Ctrl-C reaches only the launcher, which then stops the
        # nodes in order instead of every process receiving it at once.
        process = subprocess.Popen(spec.command(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, env=env,
                                   stdin=subprocess.DEVNULL, start_new_session=True, text=True, bufsize=1,
                                   errors="replace")
        reader = threading.Thread(target=self._forward_output, args=(spec.name, process), daemon=True)
        reader.start()
        self._children.append(_Child(spec, process, reader))
        self._say(f"started '{spec.name}' ({spec.package}/{spec.executable.name}, pid {process.pid})")

    def _forward_output(self, name: str, process: subprocess.Popen) -> None:
        for line in process.stdout:
            with self._print_lock:
                self._out.write(f"[{name}] {line.rstrip()}\n")
                self._out.flush()
        self._events.put(("exit", name))

    def _on_signal(self, signum, _frame) -> None:
        self._events.put(("signal", signal.Signals(signum).name))

    def _stop_all(self) -> list[str]:
        """Stop every running node (module docstring); returns what went wrong, one entry per node."""
        stopping = [_Stopping(c, self._grace_s(c)) for c in self._children if c.process.poll() is None]
        for entry in stopping:
            _signal_group(entry.child.process, signal.SIGINT)
        failures: list[str] = []
        announced_wait = False
        while stopping:
            time.sleep(0.02)
            now = time.monotonic()
            hurry = self._drain_signals()
            if hurry:
                self._say(f"received {hurry} while stopping; terminating the nodes that are still running")
            for entry in list(stopping):
                code = entry.child.process.poll()
                if code is not None:
                    stopping.remove(entry)
                    failure = entry.outcome(code)
                    if failure:
                        failures.append(failure)
                        self._say(f"ERROR: {failure}")
                    continue
                if hurry or now >= entry.deadline:
                    message = entry.escalate(now, hurried=bool(hurry))
                    if message:
                        self._say(message)
            slow = [e.child.spec.name for e in stopping if e.stage == 0 and e.grace_s > 5.0 and now - e.since > 5.0]
            if slow and not announced_wait:
                announced_wait = True
                self._say(f"waiting for {', '.join(slow)} to finish (writing results?); "
                          f"up to {max(e.grace_s for e in stopping):g} s")
        for child in self._children:
            child.reader.join(timeout=1.0)
        return failures

    def _grace_s(self, child: _Child) -> float:
        own = child.spec.stop_timeout_s
        return self._stop_timeout_s if own is None else own

    def _drain_signals(self) -> str:
        """The name of a signal the launcher received since the last look ('' if none); other events stay."""
        name, kept = "", []
        while True:
            try:
                kind, value = self._events.get_nowait()
            except queue.Empty:
                break
            if kind == "signal":
                name = value
            else:
                kept.append((kind, value))
        for event in kept:
            self._events.put(event)
        return name

    def _say(self, text: str) -> None:
        with self._print_lock:
            self._out.write(f"[launch] {text}\n")
            self._out.flush()


class _Stopping:
    """One node on its way down: SIGINT sent, then SIGTERM and SIGKILL when it outlives each grace period."""

    _LATER = ((signal.SIGTERM, 2.0), (signal.SIGKILL, 2.0))

    def __init__(self, child: _Child, grace_s: float):
        self.child, self.grace_s = child, grace_s
        self.since = time.monotonic()
        self.deadline = self.since + grace_s
        self.stage = 0                  # 0: SIGINT sent; 1: SIGTERM sent; 2: SIGKILL sent
        self.killed_by: signal.Signals | None = None

    def escalate(self, now: float, hurried: bool) -> str:
        if self.stage >= len(self._LATER):
            return ""
        sig, grace_s = self._LATER[self.stage]
        name = self.child.spec.name
        if self.stage == 0:
            why = ("on a second signal" if hurried else
                   f"it did not stop within {self.grace_s:g} s of SIGINT and may still have been writing its "
                   f"results (give it longer: stop_timeout_s in the graph file, or --stop-timeout)")
            message = f"ERROR: node '{name}' is being killed ({sig.name}): {why}"
        else:
            message = f"ERROR: node '{name}' did not stop within {self._LATER[self.stage - 1][1]:g} s of " \
                      f"{self._LATER[self.stage - 1][0].name}; sending {sig.name}"
        _signal_group(self.child.process, sig)
        self.killed_by = sig
        self.stage += 1
        self.deadline = now + grace_s
        return message

    def outcome(self, code: int) -> str:
        """'' for a clean stop, else what went wrong."""
        name = self.child.spec.name
        if self.killed_by is not None:
            return (f"node '{name}' was killed by {self.killed_by.name} after {time.monotonic() - self.since:.1f} s "
                    "of stopping; its results may be missing or incomplete")
        if code in (0, -signal.SIGINT):   # a process without a handler dies of the SIGINT it was sent: a stop
            return ""
        return f"node '{name}' exited with status {_describe_status(code)} while stopping"


def _signal_group(process: subprocess.Popen, sig: signal.Signals) -> None:
    try:
        os.killpg(process.pid, sig)
    except ProcessLookupError:
        pass


def _describe_status(code: int) -> str:
    if code < 0:
        return f"{code} (killed by {signal.Signals(-code).name})"
    return str(code)
