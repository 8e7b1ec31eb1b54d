"""The playback clock: whole frames from elapsed time; play, pause, step, speed."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fvvgraph.errors import InputError
from fvvgraph.player.clock import SPEEDS, Clock


def test_frames_follow_time_and_fractions_carry_over() -> None:
    clock = Clock(30.0)
    assert clock.tick(0.1) == 3
    assert [clock.tick(1 / 60) for _ in range(4)] == [0, 1, 0, 1]
    assert clock.tick(0.0) == 0


def test_pause_stops_time_but_steps_still_show() -> None:
    clock = Clock(30.0)
    clock.pause()
    assert clock.tick(5.0) == 0
    clock.step()
    clock.step(2)
    assert clock.tick(5.0) == 3
    assert clock.tick(5.0) == 0
    assert clock.toggle() is True and clock.tick(0.1) == 3


def test_speed_scales_time_and_steps_through_presets() -> None:
    clock = Clock(30.0, speed=2.0)
    assert clock.tick(0.5) == 30
    assert clock.faster() == 4.0 and clock.faster() == 4.0  # the top speed stays
    for expected in reversed(SPEEDS[:-1]):
        assert clock.slower() == expected
    assert clock.slower() == SPEEDS[0]


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"fps": 0.0}, "fps"), ({"fps": 30.0, "speed": 0.0}, "speed"),
    ({"fps": math.inf}, "fps")], ids=["fps0", "speed0", "fps-inf"])
def test_bad_settings_are_refused(kwargs: dict, match: str) -> None:
    with pytest.raises(InputError, match=match):
        Clock(**kwargs)


def test_time_cannot_run_backwards() -> None:
    with pytest.raises(InputError, match=">= 0"):
        Clock(30.0).tick(-0.1)
    with pytest.raises(InputError, match="forwards"):
        Clock(30.0).step(-1)


@settings(max_examples=60, deadline=None)
@given(ticks=st.lists(st.floats(0.0, 0.2), min_size=1, max_size=60),
       fps=st.sampled_from([24.0, 29.97, 30.0, 60.0]), speed=st.sampled_from(SPEEDS))
def test_many_short_ticks_add_up_like_one_long_one(ticks: list[float], fps: float,
                                                   speed: float) -> None:
    clock = Clock(fps, speed=speed)
    shown = sum(clock.tick(t) for t in ticks)
    exact = sum(ticks) * fps * speed
    assert math.floor(exact) - 1 <= shown <= math.floor(exact + 1e-6)
