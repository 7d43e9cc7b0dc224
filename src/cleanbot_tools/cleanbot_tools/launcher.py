"""Bring up a node graph as child processes, prefix their output with the node name, and stop them together.

Stops every node (SIGINT, then SIGTERM, then SIGKILL after grace periods) when the user presses Ctrl-C,
when a required node exits, or at an optional time limit. Exit status: 0 when a required node finished
with status 0 (the graph's work is done), 1 when a required node failed or the time limit passed, 130 on Ctrl-C.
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
        try:
            return self._run(timeout_s)
        finally:
            self._stop_all()
            for sig, handler in previous.items():
                signal.signal(sig, handler)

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

    def _stop_all(self) -> None:
        alive = [c for c in self._children if c.process.poll() is None]
        for sig, grace_s in ((signal.SIGINT, self._stop_timeout_s), (signal.SIGTERM, 2.0), (signal.SIGKILL, 2.0)):
            if not alive:
                break
            for child in alive:
                _signal_group(child.process, sig)
            end = time.monotonic() + grace_s
            for child in alive:
                try:
                    child.process.wait(timeout=max(0.0, end - time.monotonic()))
                except subprocess.TimeoutExpired:
                    pass
            still = [c for c in alive if c.process.poll() is None]
            if still and sig != signal.SIGKILL:
                names = ", ".join(c.spec.name for c in still)
                self._say(f"{names} did not stop within {grace_s:g} s of {sig.name}")
            alive = still
        for child in self._children:
            child.reader.join(timeout=1.0)

    def _say(self, text: str) -> None:
        with self._print_lock:
            self._out.write(f"[launch] {text}\n")
            self._out.flush()


def _signal_group(process: subprocess.Popen, sig: signal.Signals) -> None:
    try:
        os.killpg(process.pid, sig)
    except ProcessLookupError:
        pass


def _describe_status(code: int) -> str:
    if code < 0:
        return f"{code} (killed by {signal.Signals(-code).name})"
    return str(code)
