"""The `cleanbot` command: run one node, bring up a node graph, and inspect topics without ros2cli.

    cleanbot run <package> <executable> [args...] [--ros-args ...]
    cleanbot launch <graph.yaml | graph name in config/graphs> [--timeout S] [--stop-timeout S]
    cleanbot topics [-t]
    cleanbot echo <topic> [--type pkg/msg/Name] [--count N]
    cleanbot hz <topic> [--window N] [--duration S]
"""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from cleanbot_tools.errors import UserError


def _run(args: argparse.Namespace) -> int:
    from cleanbot_tools.ament import find_executable
    from cleanbot_tools.params_file import params_files_in_ros_args, validate_params_file

    executable = find_executable(args.package, args.executable)
    for path in params_files_in_ros_args(args.arguments):
        validate_params_file(path)
    sys.stdout.flush()
    # Replace this process, as `ros2 run` does: signals and the exit status are the node's own.
    os.execv(str(executable), [str(executable), *args.arguments])


def _launch(args: argparse.Namespace) -> int:
    from cleanbot_tools.graph import load_graph
    from cleanbot_tools.launcher import GraphLauncher

    path = Path(args.graph)
    if not path.exists() and path.suffix == "" and len(path.parts) == 1:
        path = _config_dir() / "graphs" / f"{args.graph}.yaml"
    graph = load_graph(path)
    return GraphLauncher(graph, stop_timeout_s=args.stop_timeout).run(timeout_s=args.timeout)


def _config_dir() -> Path:
    """config/ of the checkout: CLEANBOT_CONFIG, else the working directory's config/."""
    return Path(os.environ.get("CLEANBOT_CONFIG", "config"))


def _topics(args: argparse.Namespace) -> int:
    from cleanbot_tools.introspection import list_topics
    return list_topics(args.wait, args.show_types)


def _echo(args: argparse.Namespace) -> int:
    from cleanbot_tools.introspection import echo_topic
    return echo_topic(args.topic, args.type, args.count, args.timeout, args.max_array)


def _hz(args: argparse.Namespace) -> int:
    from cleanbot_tools.introspection import measure_rate
    return measure_rate(args.topic, args.type, args.window, args.duration, args.timeout)


def _positive_seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of seconds, got '{text}'") from None
    if not 0 < value < float("inf"):
        raise argparse.ArgumentTypeError(f"expected a positive number of seconds, got '{text}'")
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="cleanbot", description="Run and inspect cleanbot nodes.")
    verbs = parser.add_subparsers(dest="verb", required=True, metavar="VERB")

    run = verbs.add_parser("run", help="run one node from the ament index, as `ros2 run` does")
    run.add_argument("package")
    run.add_argument("executable")
    run.add_argument(
        "arguments", nargs=argparse.REMAINDER, help="passed to the node (e.g. --ros-args --params-file f.yaml)"
    )
    run.set_defaults(func=_run)

    launch = verbs.add_parser("launch", help="bring up a node graph described in config/graphs")
    launch.add_argument("graph", help="a graph YAML file, or the name of one in config/graphs/")
    launch.add_argument(
        "--timeout", type=float, default=None, help="stop every node after this many seconds (status 1)"
    )
    launch.add_argument(
        "--stop-timeout", type=_positive_seconds, default=5.0,
        help="seconds a node gets to stop after SIGINT unless its graph entry sets stop_timeout_s; a node still "
             "running then is killed, and the exit status is 1")
    launch.set_defaults(func=_launch)

    topics = verbs.add_parser("topics", help="list the topics on this ROS_DOMAIN_ID")
    topics.add_argument("-t", "--show-types", action="store_true")
    topics.add_argument("--wait", type=float, default=1.0, help="seconds of discovery before listing")
    topics.set_defaults(func=_topics)

    echo = verbs.add_parser("echo", help="print the messages of a topic")
    echo.add_argument("topic")
    echo.add_argument("--type", help="message type (pkg/msg/Name); discovered when omitted")
    echo.add_argument("--count", type=int, default=0, help="stop after N messages (0: run until Ctrl-C)")
    echo.add_argument("--timeout", type=float, default=5.0, help="seconds to wait for the topic and a first message")
    echo.add_argument("--max-array", type=int, default=16, help="array elements shown before cutting")
    echo.set_defaults(func=_echo)

    hz = verbs.add_parser("hz", help="measure the publishing rate of a topic")
    hz.add_argument("topic")
    hz.add_argument("--type", help="message type (pkg/msg/Name); discovered when omitted")
    hz.add_argument("--window", type=int, default=100, help="messages the rate is averaged over")
    hz.add_argument("--duration", type=float, default=0.0, help="stop after this many seconds (0: until Ctrl-C)")
    hz.add_argument("--timeout", type=float, default=5.0, help="seconds to wait for the topic and a first message")
    hz.set_defaults(func=_hz)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    from cleanbot_tools.ament import ensure_ament_prefix, use_large_data_transport
    ensure_ament_prefix()
    use_large_data_transport()
    try:
        return args.func(args)
    except UserError as exc:
        print(f"cleanbot {args.verb}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
