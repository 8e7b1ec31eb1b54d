"""The playback clock: turns elapsed time into whole animation frames (play, pause, step, speed).

It is apart from drawing (as moderngl-window keeps its timers): the window feeds it the time
between two redraws, the offscreen writer feeds it exactly one frame's worth, so offscreen output
does not depend on how fast the machine renders.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from fvvgraph.errors import InputError

__all__ = ["SPEEDS", "Clock"]

#: The speeds ``faster``/``slower`` step through (multiples of real time).
SPEEDS = (0.125, 0.25, 0.5, 1.0, 1.5, 2.0, 4.0)


@dataclass
class Clock:
    """Animation time for a clip rate ``fps``.

    Parameters
    ----------
    fps : float
        Animation frames per second at speed 1.
    speed : float
        Multiple of real time (> 0).
    playing : bool
        Whether time advances; while paused only :meth:`step` moves the animation.

    Examples
    --------
    >>> clock = Clock(30.0)
    >>> clock.tick(0.1)      # 0.1 s at 30 fps
    3
    >>> clock.pause(); clock.step(); clock.tick(1.0)
    1
    """

    fps: float
    speed: float = 1.0
    playing: bool = True
    _fraction: float = field(default=0.0, repr=False)
    _pending: int = field(default=0, repr=False)

    def __post_init__(self) -> None:
        if not (self.fps > 0 and self.fps < float("inf")):
            raise InputError(f"clock: 'fps' must be a positive number, got {self.fps!r}")
        self.set_speed(self.speed)

    def set_speed(self, speed: float) -> None:
        """Set the playback speed, a positive multiple of real time."""
        if not (speed > 0 and speed <= 64):
            raise InputError(f"clock: 'speed' must be in (0, 64], got {speed!r}")
        self.speed = float(speed)

    def faster(self) -> float:
        """Step up to the next speed of :data:`SPEEDS`; returns the new speed."""
        higher = [s for s in SPEEDS if s > self.speed + 1e-9]
        self.set_speed(higher[0] if higher else self.speed)
        return self.speed

    def slower(self) -> float:
        """Step down to the previous speed of :data:`SPEEDS`; returns the new speed."""
        lower = [s for s in SPEEDS if s < self.speed - 1e-9]
        self.set_speed(lower[-1] if lower else self.speed)
        return self.speed

    def play(self) -> None:
        self.playing = True

    def pause(self) -> None:
        self.playing = False
        self._fraction = 0.0

    def toggle(self) -> bool:
        """Play if paused, pause if playing; returns whether it now plays."""
        if self.playing:
            self.pause()
        else:
            self.play()
        return self.playing

    def step(self, frames: int = 1) -> None:
        """Queue ``frames`` frames to show at the next :meth:`tick`, playing or not."""
        if frames < 0:
            raise InputError(f"clock: can only step forwards, got {frames}")
        self._pending += int(frames)

    def tick(self, seconds: float) -> int:
        """Advance by ``seconds`` of real time; returns how many frames to move on (>= 0).

        Fractions of a frame carry over to the next tick, so many short ticks add up exactly
        as one long one.
        """
        if not seconds >= 0:
            raise InputError(f"clock: elapsed time must be >= 0 s, got {seconds!r}")
        frames, self._pending = self._pending, 0
        if self.playing:
            # Rounding guards against 0.1 * 30 = 2.9999999999999996 losing a frame.
            exact = round(self._fraction + seconds * self.fps * self.speed, 9)
            whole = int(exact)
            self._fraction = exact - whole
            frames += whole
        return frames
