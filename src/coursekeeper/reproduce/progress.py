"""Progress of a reproduction: one line per stage, through a callable the caller chooses."""
from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any


def stages(progress: Callable[[str], Any] | None, n: int,
           clock: Callable[[], float] = time.perf_counter) -> Callable[[str], None]:
    """``stage(text)``: announce the start of the next of ``n`` stages as one line
    ``"[i/n] text"`` (with the time the previous stage took) through ``progress(line)``;
    nothing if ``progress`` is None."""
    state = {"i": 0, "t": clock()}

    def stage(text):
        state["i"] += 1
        if progress is not None:
            now = clock()
            took = f" (previous stage {now - state['t']:.1f} s)" if state["i"] > 1 else ""
            progress(f"[{state['i']}/{n}] {text}{took}")
            state["t"] = now
    return stage
