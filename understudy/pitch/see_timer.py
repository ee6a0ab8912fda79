"""rcssserver's see timer: at which instants of the simulated clock a player gets its sees.

What rcssserver 19 does (`StandardTimer::run`, `SynchTimer::run`, `Stadium::doSendVisuals`,
`VisualSenderPlayerV1::sendVisual`, `Player::change_view`, `Player::synch_see`):

- Its main loop runs every 10 ms (`TIMEDELTA`). Each `simulator_step` (100 ms) it steps the
  simulation and sends every `sense_body`. Every quarter of `send_step` (37.5 ms), rounded up to
  the loop's 10 ms, it *offers* every player a see: in each `lcm(simulator_step, send_step)`
  period (300 ms) at 40, 80, 120, 150, 190, 230, 270 and 300 ms, so 0, 40, 80 ms into the
  first cycle of the period, 20, 50, 90 into the second and 30, 70 into the third.
- Each player counts the offers from its connection on (the count starts at 0 when its
  `init` is taken) and takes every n-th: n = 2, 4, 8 for a narrow, normal, wide view, halved
  in low quality. So a normal view sees every 150 ms at a fixed pair of offsets in the cycle
  (0/50, 20/70, 30/80 or 40/90 ms), and which pair depends only on the 10 ms loop turn in
  which the `init` was taken. A view change keeps the count.
- A synch-see player (protocol 18 on, or after `(synch_see)`) is offered one see a cycle,
  `synch_see_offset` ms (0) into it, and takes every n-th: n = 1, 2, 3 (narrow, normal, wide).
- In real time the loop takes the datagrams first, then steps and sends: an `init` that
  arrived during a turn's sleep is taken at the next 10 ms turn, and that turn's offer counts.
  In synch mode the server reads datagrams only while it waits for `(done)`, after the offers
  of the turn `synch_offset` ms (60) into the cycle, so a player counts from the turn after it.

Times here are simulated ms since the timer started; cycle k (k = 1, 2, ...) starts, with its
`sense_body`, at k * `simulator_step`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final

__all__ = ["TIMER_MS", "SeeCount", "SeeTimer", "see_interval"]

TIMER_MS: Final = 10  # rcssserver's main loop period (TIMEDELTA)
_INTERVAL: Final = {"narrow": 2, "normal": 4, "wide": 8}
_SYNCH_INTERVAL: Final = {"narrow": 1, "normal": 2, "wide": 3}


def see_interval(width: str, quality: str, synch: bool) -> int:
    """How many offers a player lets pass per see: its view's `M_visual_send_interval`."""
    if synch:
        return _SYNCH_INTERVAL.get(width, 2)
    n = _INTERVAL.get(width, 4)
    return max(1, n // 2) if quality == "low" else n


@dataclass(frozen=True, slots=True)
class SeeTimer:
    """The server's see offers for one set of step parameters (all in ms)."""

    sim_step: int = 100
    send_step: int = 150
    synch_see_offset: int = 0
    synch_offset: int = 60

    @property
    def period(self) -> int:
        """After this many ms the offers repeat."""
        return math.lcm(self.sim_step, self.send_step, TIMER_MS)

    def period_offers(self) -> tuple[int, ...]:
        """The offer instants within one period, in [0, period)."""
        quarter = self.send_step / 4
        out = set()
        for c in range(1, round(self.period / quarter) + 1):
            t = math.ceil(c * quarter / TIMER_MS - 1e-9) * TIMER_MS
            out.add(t % self.period)  # the one at the period's end opens the next
        return tuple(sorted(out))

    def offers(self, start: float, end: float) -> list[int]:
        """The offer instants in [start, end)."""
        out: list[int] = []
        base = math.floor(start / self.period) * self.period
        table = self.period_offers()
        while base < end:
            out.extend(base + t for t in table if start <= base + t < end)
            base += self.period
        return out

    def schedule(self, joined: float, cycles: range, interval: int = 4) -> list[tuple[int, int]]:
        """(cycle, ms into it) of each timed see in `cycles` of a player counting offers from
        `joined`, its view unchanged (4: normal, high quality)."""
        count = SeeCount(joined)
        out = []
        for n in cycles:
            start = self.cycle_start(n)
            for at in self.offers(start, start + self.sim_step):
                if count.offer(at, interval):
                    out.append((n, at - start))
        return out

    def cycle_start(self, cycle: int) -> int:
        """When cycle `cycle` (1, 2, ...) starts: its step and sense_body."""
        return cycle * self.sim_step

    def synch_offer(self, cycle: int) -> int:
        """The instant of cycle `cycle`'s synch see offer."""
        return self.cycle_start(cycle) + self.synch_see_offset

    def joined_real_time(self, arrival: float) -> int:
        """From which instant a player whose `init` arrived at `arrival` counts offers, with
        the real-time loop: the next 10 ms turn."""
        return math.ceil(arrival / TIMER_MS - 1e-9) * TIMER_MS

    def joined_synch(self, cycle: int) -> int:
        """From which instant a player counts offers when its `init` came while the server
        waited for cycle `cycle`'s `(done)` (synch mode): the turn after that wait."""
        return self.cycle_start(cycle) + self.synch_offset + TIMER_MS


@dataclass
class SeeCount:
    """One player's count of see offers (`VisualSenderPlayer::M_sendcnt`)."""

    joined: float
    count: int = 0

    def offer(self, at: float, interval: int) -> bool:
        """An offer at `at`: True when the player takes it as a see."""
        if at < self.joined:
            return False
        self.count += 1
        if self.count >= interval:
            self.count = 0
            return True
        return False
