"""Switching between the knowledge base ("pr") and the FL adaptive autopilot ("LF")
(Borkowski §2.4).

The paper's rule, evaluated once per KB decision period with the Region index ``k`` of the
measured state (docs/borkowski.md §5):

* **KB -> FL** after ``n_pr_lf`` consecutive periods in which the index was *not* reduced
  (``k(t) >= k(t - dt)``) and the state was not close to the zero region (``k > k_close``) —
  the knowledge base no longer matches the ship; at once if the KB has no finite decision.
* **FL -> KB** after ``n_lf_pr`` consecutive periods in which the KB's decisions, evaluated
  alongside the FL, reduce the region index (its best decision leads to ``min K < k(t)``) or
  the state is close to the zero region (``k <= k_close``).  This is our reading
  (``fl_progress="predicted"``): read literally as a drop of the *measured* index under the FL's
  own rudder (``fl_progress="measured"``), the condition almost never holds on approach — a
  slower-than-optimal FL lowers the index by only 0.2-0.5 per period — and the KB took over
  only once FL had settled (measured on the Mariner, 90 deg alteration).

Counters reset whenever their condition breaks (hysteresis).  The ``"simple"`` rule (ours,
docs/borkowski.md §5) switches to KB whenever it has a finite decision.
"""
from __future__ import annotations

from ..errors import ConfigError
from .region import INF

KB, FL = "KB", "FL"

#: the paper's switching counters, n_pr-LF = n_LF-pr = 5 (Borkowski §2.4): the one default,
#: used by :class:`Switch` and so by the ``kb`` and ``kb-hybrid`` factories
N_SWITCH = 5


class Switch:
    """Mode logic with the counters of the paper (n_pr-LF = n_LF-pr = 5).

    Parameters
    ----------
    n_pr_lf : int
        Consecutive KB periods without progress before handing over to FL.
    n_lf_pr : int
        Consecutive FL periods with progress before handing over to KB.
    k_close : int
        Region index counted as "close to the zero region".
    rule : {"paper", "simple"}
    start : {"FL", "KB"}
    fl_progress : {"predicted", "measured"}
        Reading of "decisions lead to a reduction of the index" while FL steers.
    """

    def __init__(self, n_pr_lf: int = N_SWITCH, n_lf_pr: int = N_SWITCH, k_close: int = 1,
                 rule: str = "paper", start: str = FL, fl_progress: str = "predicted") -> None:
        if n_pr_lf < 1 or n_lf_pr < 1 or k_close < 0:
            raise ConfigError(f"switch counters n_pr_lf={n_pr_lf}, n_lf_pr={n_lf_pr} must be >= 1, "
                              f"k_close={k_close} >= 0")
        if rule not in ("paper", "simple"):
            raise ConfigError(f"switch rule = {rule!r}: accepted paper, simple")
        if start not in (KB, FL):
            raise ConfigError(f"switch start = {start!r}: accepted KB, FL")
        self.n_pr_lf, self.n_lf_pr, self.k_close = int(n_pr_lf), int(n_lf_pr), int(k_close)
        if fl_progress not in ("predicted", "measured"):
            raise ConfigError(f"switch fl_progress = {fl_progress!r}: accepted predicted, measured")
        self.rule, self.start, self.fl_progress = rule, start, fl_progress
        self.reset()

    def reset(self) -> None:
        self.mode = self.start
        self.k_prev = int(INF)
        self.bad = 0     # KB periods without progress
        self.good = 0    # FL periods with progress
        self.n_switches = 0

    def update(self, k: int, kmin: int) -> str:
        """Feed one KB period: Region index ``k`` of the measured state and ``kmin``, the index
        the KB's best decision leads to (INF: no decision).  Returns the mode for the coming
        period."""
        k, kmin = int(k), int(kmin)
        has_decision = kmin < INF
        progress = bool(k < self.k_prev and k < INF)
        close = k <= self.k_close
        old = self.mode
        if self.rule == "simple":
            self.mode = KB if has_decision else FL
        elif self.mode == KB:
            self.good = 0
            if not has_decision:
                self.mode = FL
            else:
                self.bad = 0 if (progress or close) else self.bad + 1
                if self.bad >= self.n_pr_lf:
                    self.mode = FL
        else:
            self.bad = 0
            if self.fl_progress == "predicted":
                progress = bool(kmin < k)
            self.good = self.good + 1 if (has_decision and (progress or close)) else 0
            if self.good >= self.n_lf_pr:
                self.mode = KB
        if self.mode != old:
            self.n_switches += 1
            self.bad = self.good = 0
        self.k_prev = k
        return self.mode
