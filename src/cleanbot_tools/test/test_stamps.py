import pytest

from cleanbot_tools.stamps import s_to_stamp, stamp_to_s


@pytest.mark.parametrize("seconds", [0.0, 0.1, 1.999999999, 12345.678901234])
def test_stamps_round_trip_to_the_nanosecond(seconds):
    stamp = s_to_stamp(seconds)
    assert 0 <= stamp.nanosec < 1_000_000_000
    assert abs(stamp_to_s(stamp) - seconds) < 1e-9


@pytest.mark.parametrize("seconds", [-1.0, float("nan"), float("inf")])
def test_negative_or_non_finite_times_are_rejected(seconds):
    with pytest.raises(ValueError):
        s_to_stamp(seconds)
