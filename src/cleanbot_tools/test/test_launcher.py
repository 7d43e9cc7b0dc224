"""The launcher on plain shell processes: what it does when a node dies, finishes, or the user interrupts."""
import io
import os
import signal
import sys
import threading
import time
from pathlib import Path

from cleanbot_tools.graph import GraphSpec, NodeSpec
from cleanbot_tools.launcher import EXIT_DONE, EXIT_FAILED, EXIT_INTERRUPTED, GraphLauncher


def _script(tmp_path: Path, name: str, body: str) -> Path:
    path = tmp_path / name
    path.write_text(f"#!/bin/sh\n{body}\n")
    path.chmod(0o755)
    return path


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return Path(f"/proc/{pid}").exists() and "zombie" not in Path(f"/proc/{pid}/status").read_text().lower()


def _pids(output: str) -> list[int]:
    return [int(line.rsplit("pid ", 1)[1].rstrip(")")) for line in output.splitlines() if "started '" in line]


def test_required_node_failure_stops_the_others_and_returns_failure(tmp_path):
    sleeper = _script(tmp_path, "sleeper", "echo ready; exec sleep 60")
    crasher = _script(tmp_path, "crasher", "sleep 0.5; echo dying; exit 3")
    graph = GraphSpec(tmp_path, "", (NodeSpec("sleeper", "p", sleeper), NodeSpec("crasher", "p", crasher)))
    out = io.StringIO()
    code = GraphLauncher(graph, out=out, stop_timeout_s=2.0).run(timeout_s=30)
    text = out.getvalue()
    assert code == EXIT_FAILED
    assert "required node 'crasher' exited with status 3" in text
    assert "[sleeper] ready" in text and "[crasher] dying" in text
    assert not any(_alive(pid) for pid in _pids(text))


def test_optional_node_exit_keeps_the_graph_running_until_the_required_one_finishes(tmp_path):
    optional = _script(tmp_path, "optional", "exit 1")
    worker = _script(tmp_path, "worker", "sleep 1; echo done")
    graph = GraphSpec(
        tmp_path, "", (NodeSpec("optional", "p", optional, required=False), NodeSpec("worker", "p", worker))
    )
    out = io.StringIO()
    assert GraphLauncher(graph, out=out).run(timeout_s=30) == EXIT_DONE
    assert "node 'optional' exited with status 1 (not required" in out.getvalue()
    assert "required node 'worker' finished" in out.getvalue()


def test_node_ignoring_sigint_is_killed_loudly_and_the_graph_fails(tmp_path):
    stubborn = _script(tmp_path, "stubborn", "trap '' INT; echo up; while true; do sleep 0.1; done")
    quick = _script(tmp_path, "quick", "sleep 0.5")
    graph = GraphSpec(tmp_path, "", (NodeSpec("stubborn", "p", stubborn), NodeSpec("quick", "p", quick)))
    out = io.StringIO()
    # 'quick' finished its work with status 0, but a node had to be killed: its results may be incomplete.
    assert GraphLauncher(graph, out=out, stop_timeout_s=0.5).run(timeout_s=30) == EXIT_FAILED
    text = out.getvalue()
    assert "ERROR: node 'stubborn' is being killed (SIGTERM): it did not stop within 0.5 s of SIGINT" in text
    assert "node 'stubborn' was killed by SIGTERM" in text and "exit status 1" in text
    assert not any(_alive(pid) for pid in _pids(text))


def _writer(tmp_path: Path, name: str, seconds: float) -> Path:
    """A node that, on SIGINT, spends `seconds` writing its result file, then exits 0 (as map_builder does)."""
    result = tmp_path / f"{name}.result"
    return _script(tmp_path, name, f"""
trap 'sleep {seconds}; echo written > {result}; exit 0' INT
echo up
while true; do sleep 0.05; done""")


def test_a_node_writing_its_results_gets_its_own_stop_timeout(tmp_path):
    writer = _writer(tmp_path, "writer", 2.0)
    quick = _script(tmp_path, "quick", "sleep 1")
    graph = GraphSpec(tmp_path, "", (NodeSpec("writer", "p", writer, stop_timeout_s=20.0),
                                     NodeSpec("quick", "p", quick)))
    out = io.StringIO()
    # The launcher's default of 0.5 s would kill the writer half-way; its graph entry gives it 20 s.
    assert GraphLauncher(graph, out=out, stop_timeout_s=0.5).run(timeout_s=30) == EXIT_DONE, out.getvalue()
    assert (tmp_path / "writer.result").read_text() == "written\n"
    assert "ERROR" not in out.getvalue() and "killed" not in out.getvalue()


def test_a_node_killed_while_writing_is_named_and_the_status_is_1(tmp_path):
    writer = _writer(tmp_path, "writer", 30.0)
    quick = _script(tmp_path, "quick", "sleep 1")
    graph = GraphSpec(tmp_path, "", (NodeSpec("writer", "p", writer, stop_timeout_s=1.0),
                                     NodeSpec("quick", "p", quick)))
    out = io.StringIO()
    start = time.monotonic()
    assert GraphLauncher(graph, out=out, stop_timeout_s=60.0).run(timeout_s=30) == EXIT_FAILED
    assert time.monotonic() - start < 15     # its own 1 s, not the default's 60 s
    text = out.getvalue()
    assert "ERROR: node 'writer' is being killed (SIGTERM): it did not stop within 1 s of SIGINT" in text
    assert "node 'writer' was killed by SIGTERM" in text and "results may be missing or incomplete" in text
    assert not (tmp_path / "writer.result").exists()
    assert not any(_alive(pid) for pid in _pids(text))


def test_a_node_failing_while_it_stops_makes_the_status_1(tmp_path):
    failing = _script(tmp_path, "failing", "trap 'echo cannot save; exit 4' INT; while true; do sleep 0.05; done")
    quick = _script(tmp_path, "quick", "sleep 1")
    graph = GraphSpec(tmp_path, "", (NodeSpec("failing", "p", failing), NodeSpec("quick", "p", quick)))
    out = io.StringIO()
    assert GraphLauncher(graph, out=out).run(timeout_s=30) == EXIT_FAILED
    assert "node 'failing' exited with status 4 while stopping" in out.getvalue()


def test_time_limit_stops_everything_with_failure(tmp_path):
    sleeper = _script(tmp_path, "sleeper", "exec sleep 60")
    graph = GraphSpec(tmp_path, "", (NodeSpec("sleeper", "p", sleeper),))
    out = io.StringIO()
    start = time.monotonic()
    assert GraphLauncher(graph, out=out).run(timeout_s=0.5) == EXIT_FAILED
    assert time.monotonic() - start < 10
    assert "time limit of 0.5 s reached" in out.getvalue()


def test_sigint_to_the_launcher_stops_all_nodes(tmp_path):
    sleeper = _script(tmp_path, "sleeper", "echo up; exec sleep 60")
    graph = GraphSpec(tmp_path, "", (NodeSpec("a", "p", sleeper), NodeSpec("b", "p", sleeper)))
    out = io.StringIO()
    timer = threading.Timer(1.0, lambda: os.kill(os.getpid(), signal.SIGINT))
    timer.start()
    try:
        code = GraphLauncher(graph, out=out).run(timeout_s=30)
    finally:
        timer.cancel()
    assert code == EXIT_INTERRUPTED
    assert "received SIGINT" in out.getvalue()
    assert not any(_alive(pid) for pid in _pids(out.getvalue()))
    assert signal.getsignal(signal.SIGINT) is not None  # the previous handler is back
    assert sys.exc_info() == (None, None, None)


def test_a_second_sigint_terminates_nodes_that_are_still_stopping(tmp_path):
    writer = _writer(tmp_path, "writer", 60.0)
    graph = GraphSpec(tmp_path, "", (NodeSpec("writer", "p", writer, stop_timeout_s=120.0),))
    out = io.StringIO()
    timers = [threading.Timer(delay, lambda: os.kill(os.getpid(), signal.SIGINT)) for delay in (1.0, 2.5)]
    for timer in timers:
        timer.start()
    start = time.monotonic()
    try:
        code = GraphLauncher(graph, out=out).run(timeout_s=30)
    finally:
        for timer in timers:
            timer.cancel()
    assert code == EXIT_INTERRUPTED and time.monotonic() - start < 15
    assert "received SIGINT while stopping" in out.getvalue()
    assert "node 'writer' was killed by SIGTERM" in out.getvalue()
