"""One stray value must not stop a stream: a guard for sequence numbers (no ROS).

Steps, stamps and /clock move forward by small amounts. A value that jumps by more than
``max_jump`` (either way) is *held*, not taken. If the next value continues from it (ahead of
it by 0 .. max_jump), the jump was real -- a restarted publisher, a new time base -- and the
stream goes on from there as a new *segment*; otherwise the held value was a *stray* and is
dropped, and the next value is judged against the stream as before. So a single bad message
costs at most itself, and a real restart costs one message.
"""
from __future__ import annotations

OK, HELD, SEGMENT, STRAY = 'ok', 'held', 'segment', 'stray'


class SequenceGuard:
    """See the module docstring. A value may move ``max_back`` back and ``max_jump`` ahead of
    the last without being held. :meth:`check` returns what to do with it:

    * ``'ok'``: use it (a repeat or a small step back is the caller's to judge);
    * ``'held'``: do not use it (yet);
    * ``'segment'``: the held value was confirmed -- this value continues from it and not from
      the stream before it -- so a new segment starts with this value (the held one is not
      replayed).

    A held value that is not confirmed is counted in :attr:`strays` (:attr:`last_stray`)."""

    def __init__(self, max_jump: int, max_back: int | None = None):
        self.max_jump = int(max_jump)
        self.max_back = self.max_jump if max_back is None else int(max_back)
        self.last: int | None = None
        self.held: int | None = None
        self.segments = 0
        self.strays = 0
        self.last_stray: int | None = None

    def _near_last(self, value: int) -> bool:
        return self.last is None or -self.max_back <= value - self.last <= self.max_jump

    def check(self, value: int) -> str:
        value = int(value)
        if self.held is not None:
            held, self.held = self.held, None
            if 0 <= value - held <= self.max_jump and not self._near_last(value):
                self.segments += 1
                self.last = value
                return SEGMENT
            self.strays += 1
            self.last_stray = held
        if self._near_last(value):
            self.last = value if self.last is None else max(self.last, value)
            return OK
        self.held = value
        return HELD
