import pytest

from cleanbot_tools.errors import UserError
from cleanbot_tools.params_file import params_files_in_ros_args, validate_params_file


def test_valid_file_with_wildcard_and_node_sections_is_accepted(tmp_path):
    path = tmp_path / "ok.yaml"
    path.write_text("/**:\n  ros__parameters:\n    a: 1\nsim:\n  ros__parameters:\n    b: 2.0\n")
    assert validate_params_file(path)["sim"]["ros__parameters"]["b"] == 2.0


def test_invalid_yaml_names_file_and_line(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("/**:\n  ros__parameters:\n    a: [1, 2\n    b: 3\n")
    with pytest.raises(UserError, match=r"bad.yaml' line \d+: invalid YAML"):
        validate_params_file(path)


def test_file_without_ros_parameters_is_rejected(tmp_path):
    path = tmp_path / "flat.yaml"
    path.write_text("sim:\n  rate_hz: 5\n")
    with pytest.raises(UserError, match="must hold a mapping|no 'ros__parameters'"):
        validate_params_file(path)


def test_missing_file_is_reported(tmp_path):
    with pytest.raises(UserError, match="does not exist"):
        validate_params_file(tmp_path / "nope.yaml")


def test_params_files_are_found_only_inside_ros_args():
    argv = [
        "--params-file",
        "not-this",
        "--ros-args",
        "-r",
        "a:=b",
        "--params-file",
        "f1.yaml",
        "--",
        "--params-file",
        "x",
    ]
    assert params_files_in_ros_args(argv) == ["f1.yaml"]
