import pytest

from cleanbot_tools.files import atomic_write


def test_atomic_write_replaces_the_file_in_one_step(tmp_path):
    path = tmp_path / "sub" / "out.txt"
    with atomic_write(path) as handle:
        handle.write("new")
    assert path.read_text() == "new"


def test_a_crash_while_writing_leaves_the_old_file_and_no_temporary(tmp_path):
    path = tmp_path / "out.txt"
    path.write_text("old")
    with pytest.raises(RuntimeError):
        with atomic_write(path) as handle:
            handle.write("half")
            raise RuntimeError("crash")
    assert path.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["out.txt"]


def test_atomic_path_renames_on_success_and_cleans_up_on_failure(tmp_path):
    from cleanbot_tools.files import atomic_path
    target = tmp_path / "map.bt"
    with atomic_path(target) as tmp:
        assert tmp.parent == tmp_path and tmp.suffix == ".bt"
        tmp.write_bytes(b"tree")
    assert target.read_bytes() == b"tree"
    with pytest.raises(OSError):
        with atomic_path(target) as tmp:
            tmp.write_bytes(b"half")
            raise OSError("writer failed")
    assert target.read_bytes() == b"tree"
    assert [p.name for p in tmp_path.iterdir()] == ["map.bt"]
