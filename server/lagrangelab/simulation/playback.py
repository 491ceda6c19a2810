"""A session's playback of two computed motions: the true one and a student's answer.

"See your answer move" (:mod:`.answer_motion`) computes both motions from the same state;
the page hands them to its live session, and while the playback lasts the session's 3D
view shows the true system along the expected motion and a translucent ghost along the
answer's, at the overlay's time — playing, paused or scrubbed — instead of the live
simulation, which waits, paused, and resumes when the playback ends.

Only numbers arrive here (no text reaches sympy): two trajectories sampled at the same
times, bounded in length (:data:`MAX_SAMPLES`); an answer's sample may be missing (its
model stopped: a singular D, a blow-up), and the ghost is hidden there.

>>> pb = Playback([0.0, 1.0], [[0.0], [1.0]], [[0.0], None])
>>> pb.seek(0.25); pb.expected_q().tolist(), pb.answer_q().tolist()
([0.25], [0.0])
>>> pb.seek(0.75); pb.answer_q() is None   # nearer the missing sample: no ghost
True
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

__all__ = ["MAX_SAMPLES", "Playback", "PlaybackError"]

MAX_SAMPLES = 512
"""Longest trajectory a playback takes (an answer's motion has at most 401 samples,
``answer_motion.MAX_SAMPLES``)."""


class PlaybackError(ValueError):
    """The trajectories do not fit (``field`` names what; the API answers 422)."""

    def __init__(self, field: str, message: str):
        super().__init__(message)
        self.field = field


class Playback:
    """Two motions q(t) on the same times, and where the overlay is in them.

    ``t`` strictly increasing (s), ``expected`` and ``answer`` one row of q per time
    (``answer`` rows may be None); :attr:`time` is the playback's time, :attr:`playing`
    whether it moves with the wall clock."""

    def __init__(
        self,
        t: Sequence[float],
        expected: Sequence[Sequence[float]],
        answer: Sequence[Sequence[float] | None],
        *,
        nq: int | None = None,
        time: float = 0.0,
        playing: bool = False,
    ):
        times = np.asarray(t, float)
        if times.ndim != 1 or not 2 <= len(times) <= MAX_SAMPLES:
            raise PlaybackError("t", f"t is a list of 2 to {MAX_SAMPLES} times")
        if not np.all(np.isfinite(times)) or not np.all(np.diff(times) > 0):
            raise PlaybackError("t", "t must be finite and strictly increasing")
        exp = np.asarray(expected, float)
        width = exp.shape[1] if exp.ndim == 2 else -1
        if exp.shape != (len(times), width) or (nq is not None and width != nq):
            want = f"{nq} numbers" if nq is not None else "numbers"
            raise PlaybackError("expected", f"expected is one row of {want} per time")
        if not np.all(np.isfinite(exp)):
            raise PlaybackError("expected", "expected must be finite")
        if len(answer) != len(times):
            raise PlaybackError("answer", "answer is one row (or null) per time")
        ans = np.full_like(exp, np.nan)
        for k, row in enumerate(answer):
            if row is None:
                continue
            r = np.asarray(row, float)
            if r.shape != (width,):
                raise PlaybackError("answer", f"answer's rows are {width} numbers or null")
            ans[k] = r  # a non-finite entry is a missing sample: no ghost there
        self.t, self.expected, self.answer = times, exp, ans
        self.time = 0.0
        self.playing = False
        self.seek(time, playing=playing)

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    def seek(self, time: float, *, playing: bool | None = None) -> None:
        """Go to ``time`` (clamped to the motion), and play or pause."""
        if not math.isfinite(time):
            raise PlaybackError("time", "time must be finite")
        self.time = float(min(max(time, self.t[0]), self.t[-1]))
        if playing is not None:
            self.playing = bool(playing)

    def advance(self, dt: float) -> bool:
        """Move on by ``dt`` seconds of motion while playing (it stops at the end); True
        if the time changed."""
        if not self.playing or dt <= 0:
            return False
        before = self.time
        self.time = min(self.time + dt, self.duration)
        if self.time >= self.duration:
            self.playing = False
        return self.time != before

    def _at(self, rows: np.ndarray) -> np.ndarray:
        """``rows`` interpolated linearly at :attr:`time` (NaN where a neighbour is)."""
        k = int(np.searchsorted(self.t, self.time, side="right")) - 1
        k = min(max(k, 0), len(self.t) - 2)
        w = (self.time - self.t[k]) / (self.t[k + 1] - self.t[k])
        if not np.all(np.isfinite(rows[k + 1])):
            return rows[k] if w < 0.5 else rows[k + 1]
        if not np.all(np.isfinite(rows[k])):
            return rows[k + 1] if w >= 0.5 else rows[k]
        return (1 - w) * rows[k] + w * rows[k + 1]

    def expected_q(self) -> np.ndarray:
        """q of the true motion at :attr:`time`."""
        return self._at(self.expected)

    def answer_q(self) -> np.ndarray | None:
        """q of the answer's motion at :attr:`time`, None where it has no sample."""
        q = self._at(self.answer)
        return q if np.all(np.isfinite(q)) else None

    def state(self) -> dict[str, float | bool]:
        return {"time": self.time, "playing": self.playing, "duration": self.duration}
