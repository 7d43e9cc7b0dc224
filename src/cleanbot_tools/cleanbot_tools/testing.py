"""pytest harness for cleanbot: in-process node tests and topic-level tests with real node processes.

Fixtures (load with `pytest_plugins = ["cleanbot_tools.testing"]`):
  ros_context      an isolated rclpy context (no discovery beyond this process) with an executor thread
  ros_graph        real node executables as processes on a ROS_DOMAIN_ID of this test alone, plus a
                   context of the test's own on that domain to publish and subscribe from
  shared_data_dir  ../shared/data (or $CLEANBOT_DATA); fails when missing under CI=true, else skips

Every wait has a deadline (`wait_for`), never a fixed sleep; processes are always stopped at teardown and
their logs are printed into the test's captured output.
"""
from __future__ import annotations

import fcntl
import os
import random
import signal
import subprocess
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path

import pytest

DOMAIN_LOCK_DIR = Path(tempfile.gettempdir()) / "cleanbot-ros-domains"
# A fresh service client waits this long after wait_for_service, and a repeatable request is sent again after
# ANSWER_RETRY_S without an answer (RosTestContext.call says why).
CLIENT_SETTLE_S = 0.2
ANSWER_RETRY_S = 3.0
# An action server seen by a client may not yet have matched the client's response readers either, and then drops
# its answer to the goal ("failed to send response (timeout)"; a goal cannot be sent twice): a test waits this
# long after wait_for_server before it sends one (wait_for_action_server).
ACTION_CLIENT_SETTLE_S = 1.0
# Services whose request may be sent twice: the parameter services and the reads of ours.
REPEATABLE_SERVICES = frozenset({"SetParameters", "GetParameters", "DescribeParameters", "ListParameters",
                                 "GetParameterTypes", "SetParametersAtomically", "GetDirtMap"})


def wait_for_action_server(wait, client, timeout_s: float, what: str) -> None:
    """Wait (with `wait`, this module's wait_for or a RosGraph's) until the action server is there, then settle."""
    wait(lambda: client.wait_for_server(timeout_sec=0.1), timeout_s, what)
    time.sleep(ACTION_CLIENT_SETTLE_S)


def wait_for(predicate: Callable[[], bool], timeout_s: float, what: str, on_timeout: Callable[[], str] | None = None):
    """Poll predicate until it is true; on the deadline fail with `what` (and extra context)."""
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            extra = on_timeout() if on_timeout else ""
            raise AssertionError(
                f"timed out after {timeout_s:g} s waiting for {what}" + (f"\n{extra}" if extra else "")
            )
        time.sleep(0.02)


class _DomainLease:
    """A ROS_DOMAIN_ID in 1..100 held by a file lock, so parallel test runs on one host never share one."""

    def __init__(self):
        DOMAIN_LOCK_DIR.mkdir(parents=True, exist_ok=True)
        candidates = list(range(1, 101))
        random.shuffle(candidates)
        for domain_id in candidates:
            handle = open(DOMAIN_LOCK_DIR / f"{domain_id}.lock", "w")
            try:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                handle.close()
                continue
            self.domain_id, self._handle = domain_id, handle
            return
        raise RuntimeError("no free ROS_DOMAIN_ID in 1..100 on this host")

    def release(self) -> None:
        fcntl.flock(self._handle, fcntl.LOCK_UN)
        self._handle.close()


class RosTestContext:
    """One rclpy context with a multi-threaded executor spinning in a background thread."""

    def __init__(self, domain_id: int):
        import rclpy
        from rclpy.executors import MultiThreadedExecutor

        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.executor = MultiThreadedExecutor(num_threads=2, context=self.context)
        self._nodes = []
        self._clients = {}
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        from rclpy.executors import ExternalShutdownException
        try:
            self.executor.spin()
        except ExternalShutdownException:
            pass

    def node(self, name: str, **kwargs):
        """A plain node in this context, spun by the executor."""
        from rclpy.node import Node
        return self.add(Node(name, context=self.context, **kwargs))

    def add(self, node):
        self._nodes.append(node)
        self.executor.add_node(node)
        return node

    def call(self, node, service_type, name: str, request, timeout_s: float = 10.0, idempotent: bool | None = None):
        """Call a service from `node` and return the response; fail with a clear message on time-out.

        wait_for_service sees the server from the client's side only: the server may not yet have matched a fresh
        client's response reader, and then drops its answer (rclpy logs "failed to send response (timeout)"). A
        fresh client therefore settles for CLIENT_SETTLE_S first, and a request that is safe to repeat (idempotent:
        by default the parameter services) is sent again every ANSWER_RETRY_S until timeout_s."""
        key = (node.get_name(), name)
        fresh = key not in self._clients
        if fresh:
            self._clients[key] = node.create_client(service_type, name)
        client = self._clients[key]
        wait_for(lambda: client.wait_for_service(timeout_sec=0.05), timeout_s, f"service {name}")
        if fresh:
            time.sleep(CLIENT_SETTLE_S)
        if idempotent is None:
            idempotent = service_type.__name__ in REPEATABLE_SERVICES
        deadline = time.monotonic() + timeout_s
        while True:
            future = client.call_async(request)
            attempt_s = min(ANSWER_RETRY_S, deadline - time.monotonic()) if idempotent else timeout_s
            try:
                wait_for(future.done, max(0.1, attempt_s), f"the answer of {name}")
                return future.result()
            except AssertionError:
                client.remove_pending_request(future)
                if not idempotent or time.monotonic() >= deadline:
                    raise

    def shutdown(self) -> None:
        import rclpy
        self.executor.shutdown(timeout_sec=2.0)
        for node in self._nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=self.context)
        self._thread.join(timeout=2.0)


class NodeProcess:
    def __init__(self, name: str, command: list[str], env: dict, log_path: Path):
        self.name, self.command, self.log_path = name, command, log_path
        self.stopped = False
        with open(log_path, "w") as log:  # the child keeps its own descriptor
            self.process = subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT, env=env,
                                            stdin=subprocess.DEVNULL, start_new_session=True)

    def output(self) -> str:
        return self.log_path.read_text(errors="replace")

    def is_running(self) -> bool:
        return self.process.poll() is None

    def wait_for_output(self, text: str, timeout_s: float) -> None:
        wait_for(lambda: text in self.output() or not self.is_running(), timeout_s,
                 f"'{text}' in the output of {self.name}", self.output)
        assert text in self.output(), (
            f"{self.name} exited ({self.process.returncode}) before printing '{text}':\n{self.output()}"
        )

    def stop(self, timeout_s: float = 5.0) -> int:
        self.stopped = True
        for sig, grace in ((signal.SIGINT, timeout_s), (signal.SIGKILL, 2.0)):
            if self.process.poll() is not None:
                break
            try:
                os.killpg(self.process.pid, sig)
            except ProcessLookupError:
                break
            try:
                self.process.wait(timeout=grace)
            except subprocess.TimeoutExpired:
                pass
        return self.process.returncode


class RosGraph:
    """Processes on one ROS_DOMAIN_ID, and a test-side context on the same domain."""

    def __init__(self, domain_id: int, log_dir: Path):
        self.domain_id, self.log_dir = domain_id, log_dir
        self.processes: list[NodeProcess] = []
        self.env = {**os.environ, "ROS_DOMAIN_ID": str(domain_id), "ROS_LOG_DIR": str(log_dir),
                    "PYTHONUNBUFFERED": "1", "RCUTILS_COLORIZED_OUTPUT": "0",
                    "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
        self._context: RosTestContext | None = None

    @property
    def context(self) -> RosTestContext:
        if self._context is None:
            previous = os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE")
            os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
            try:
                self._context = RosTestContext(self.domain_id)
            finally:
                if previous is None:
                    os.environ.pop("ROS_AUTOMATIC_DISCOVERY_RANGE")
                else:
                    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = previous
        return self._context

    def start_node(self, package: str, executable: str, *ros_args: str, name: str | None = None,
                   params_file: str | Path | None = None, params: dict | None = None) -> NodeProcess:
        """Start <prefix>/lib/<package>/<executable> as `ros2 run` would, with extra --ros-args."""
        from cleanbot_tools.ament import find_executable
        command = [str(find_executable(package, executable)), "--ros-args"]
        if name:
            command += ["-r", f"__node:={name}"]
        if params_file:
            command += ["--params-file", str(params_file)]
        for key, value in (params or {}).items():
            command += ["-p", f"{key}:={_param_text(value)}"]
        command += list(ros_args)
        return self.start_command(name or executable, command)

    def start_command(self, name: str, command: list[str], env: dict | None = None) -> NodeProcess:
        log_path = self.log_dir / f"{name}-{len(self.processes)}.log"
        process = NodeProcess(name, command, {**self.env, **(env or {})}, log_path)
        self.processes.append(process)
        return process

    def logs(self) -> str:
        return "\n".join(f"----- {p.name} ({' '.join(p.command[:1])}) -----\n{p.output()}" for p in self.processes)

    def wait_for(self, predicate: Callable[[], bool], timeout_s: float, what: str) -> None:
        """Like wait_for, but fails at once (with the logs) when a started node has died meanwhile."""
        def check() -> bool:
            if predicate():
                return True
            dead = [p for p in self.processes if not p.is_running() and not p.stopped]
            # A node may end between the two looks (a player that finishes is what the predicate waits for).
            if dead and predicate():
                return True
            if dead:
                raise AssertionError(f"{dead[0].name} exited with status {dead[0].process.returncode} while waiting "
                                     f"for {what}\n{self.logs()}")
            return False
        wait_for(check, timeout_s, what, self.logs)

    def shutdown(self) -> None:
        for process in self.processes:
            process.stop()
        if self._context is not None:
            self._context.shutdown()


def _param_text(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(_param_text(v) for v in value) + "]"
    return str(value)


def project_root(config) -> Path:
    return Path(config.rootpath)


def pytest_configure(config) -> None:
    from cleanbot_tools.ament import ensure_ament_prefix, use_large_data_transport
    ensure_ament_prefix()
    use_large_data_transport()
    # ROS 2 writes log files under ~/.ros unless told otherwise; keep them out of the user's home.
    if "ROS_LOG_DIR" not in os.environ:
        os.environ["ROS_LOG_DIR"] = tempfile.mkdtemp(prefix="cleanbot-ros-log-")


@pytest.fixture
def ros_domain_id():
    lease = _DomainLease()
    yield lease.domain_id
    lease.release()


@pytest.fixture
def ros_context(ros_domain_id, monkeypatch):
    # OFF keeps this context's entities invisible to every other process on the host.
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "OFF")
    context = RosTestContext(ros_domain_id)
    yield context
    context.shutdown()


@pytest.fixture
def ros_graph(ros_domain_id, tmp_path):
    graph = RosGraph(ros_domain_id, tmp_path)
    yield graph
    graph.shutdown()
    print(graph.logs())


@pytest.fixture(scope="session")
def shared_data_dir(pytestconfig) -> Path:
    default = project_root(pytestconfig) / ".." / "shared" / "data"
    path = Path(os.environ.get("CLEANBOT_DATA", default)).resolve()
    if not path.is_dir():
        message = (f"shared data folder {path} not found: set CLEANBOT_DATA=/path/to/shared/data "
                   "(the folder with tum/, tsplib/, gtsplib/)")
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail(message)
        pytest.skip(message)
    return path


@pytest.fixture(scope="session")
def config_dir(pytestconfig) -> Path:
    return project_root(pytestconfig) / "config"
