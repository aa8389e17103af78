"""Settings of the pilot (:class:`HelmConfig`) and the heading-source names it accepts."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

from ..errors import ConfigError
from ..units import DEG
from . import alarms as al

#: heading sentences a source can name
HEADING_SENTENCES = ("HDT", "HDG", "HDM", "THS")
#: position sentences a position source can name
POSITION_SENTENCES = ("GGA", "RMC", "GNS")


class SourceSpec(NamedTuple):
    """A heading source: ``talker`` (None: the first talker seen is latched) and sentence."""

    talker: str | None
    msg_id: str

    def __str__(self) -> str:
        return (self.talker or "") + self.msg_id


def parse_source(spec: str | None, sentences: tuple[str, ...] = HEADING_SENTENCES,
                 what: str = "heading source") -> SourceSpec | None:
    """``'HDT'`` (any talker) or ``'HEHDT'`` -> :class:`SourceSpec`; None or '' -> None.
    ``sentences``: the sentences accepted (:data:`POSITION_SENTENCES` for a position
    source).  On Signal K a heading or position source may be a ``$source`` with a dot
    (``sim.HE``, ``can0.115``): the source whose ``navigation.headingTrue`` (or
    ``navigation.position``) is taken (:mod:`coursekeeper.helm.signalk`); Signal K does not
    say from which sentence a value came, so the sentence is a placeholder (HDT, GGA)."""
    if not spec:
        return None
    if "." in spec and sentences in (HEADING_SENTENCES, POSITION_SENTENCES):
        if len(spec) > 200 or not spec.isprintable() or spec.strip() != spec:
            raise ConfigError(f"{what} {spec!r}: a Signal K $source is printable text "
                              "without spaces around it, e.g. sim.HE")
        return SourceSpec(spec, sentences[0])
    s = spec.upper()
    if len(s) == 3 and s in sentences:
        return SourceSpec(None, s)
    if len(s) == 5 and s[2:] in sentences and s[:2].isalnum():
        return SourceSpec(s[:2], s[2:])
    sk = ", or on Signal K a $source (e.g. sim." + (
        "GP" if sentences is POSITION_SENTENCES else "HE") + ")"
    raise ConfigError(f"{what} {spec!r}: accepted {', '.join(sentences)}, optionally "
                      f"with a talker (e.g. {'GP' if sentences is POSITION_SENTENCES else 'HE'}"
                      f"{sentences[0]}){sk}")


def parse_position_source(spec: str | None, what: str = "position source") -> SourceSpec | None:
    """A position source: ``GGA``, ``RMC``, ``GNS``, optionally with a talker (``GPGGA``), or
    on Signal K a ``$source`` (``sim.GP``)."""
    return parse_source(spec, POSITION_SENTENCES, what)


@dataclass(frozen=True)
class HelmConfig:
    """Settings of the pilot (SI inside).

    Parameters
    ----------
    rate_hz : Hz
        Loop rate in ship time (10-20 Hz is the design range; 1..50 accepted).
    heading_source, monitor_source : str or None
        Primary heading (``HDT``, ``HDG``, ``HDM``, ``THS``, optionally with a talker, e.g.
        ``HEHDT``; without a talker the first talker seen is latched) and the second source
        of the heading monitor (None: no monitor).
    variation : rad
        Magnetic variation (east positive) added to magnetic headings without one.
    talkers_in : frozenset or None
        Talker IDs accepted on input (None: any).
    talker_out : str
        Talker ID of our sentences (``AG``: autopilot, general).
    rudder_limit : rad or None
        Rudder-order limit (None: the ship model's gear limit; never above it).  An HTC can
        only lower it.
    bump_time : s
        Time constant of the bumpless transfer.
    sensor_timeout : s
        Age after which rate-of-turn and rudder-angle data are stale.
    speed_timeout : s
        Age after which a speed sample is stale (speed changes slowly; a log or GNSS may
        send once a second or less).
    alr_repeat : s
        Alarms are re-sent this often while present (and on every change).
    htd_period : s
        HTD status period.
    alerts : str
        Alarm sentences sent: ``ALR`` (0183 v3), ``ALF`` (IEC 61162-1 ed. 5) or ``both``.
    accept_commands : bool
        Obey HTC and ACK/ACN from the wire (off: refused and counted).
    max_gap : s
        Longest time between two ticks the autopilot is caught up over (stepped once per
        ``dt`` that passed); after a longer gap it is stepped once with its state kept.
    overload_hold : s
        The input-overload alarm stays active this long after the last dropped line.
    signalk_input : bool
        The input is a Signal K delta stream (``signalk://``): its lines
        (:mod:`~coursekeeper.helm.signalk`) are decoded; on an NMEA 0183 link they are not.
    alarm : AlarmSettings
    position_source, position_monitor : str or None
        The position fixes steered on in track control (``GGA``, ``RMC``, ``GNS``, optionally
        with a talker, or on Signal K a ``$source``; without one the first talker heard is
        latched) and the second source of the position monitor (a sentence of another talker
        than the selected one; None: no monitor).
    track_data_timeout : s
        A chart plotter's APB/XTE/RMB (``--track-source apb``) older than this is lost.
    """

    rate_hz: float = 10.0
    heading_source: str = "HDT"
    monitor_source: str | None = "HDG"
    variation: float = 0.0
    talkers_in: frozenset[str] | None = None
    talker_out: str = "AG"
    rudder_limit: float | None = None
    bump_time: float = 5.0
    sensor_timeout: float = 2.0
    speed_timeout: float = 10.0
    alr_repeat: float = 10.0
    htd_period: float = 1.0
    alerts: str = "ALR"
    accept_commands: bool = False
    max_gap: float = 2.0
    overload_hold: float = 5.0
    signalk_input: bool = False
    alarm: al.AlarmSettings = field(default_factory=al.AlarmSettings)
    position_source: str = "GGA"
    position_monitor: str | None = "GGA"
    track_data_timeout: float = 5.0

    def __post_init__(self) -> None:
        if not (1.0 <= self.rate_hz <= 50.0):
            raise ConfigError(f"pilot rate {self.rate_hz:g} Hz: accepted 1..50 (10-20 designed)")
        if parse_source(self.heading_source) is None:
            raise ConfigError("a heading source is required (HDT, HDG, HDM or THS)")
        parse_source(self.monitor_source)
        parse_position_source(self.position_source)
        parse_position_source(self.position_monitor, "position monitor source")
        if not (self.track_data_timeout > 0 and math.isfinite(self.track_data_timeout)):
            raise ConfigError(f"track data timeout {self.track_data_timeout!r} s: must be > 0")
        if self.rudder_limit is not None and not (0 < self.rudder_limit <= math.pi / 2):
            raise ConfigError(f"rudder limit {self.rudder_limit / DEG:g} deg: accepted 0 < x <= 90")
        for name in ("bump_time", "sensor_timeout", "speed_timeout", "alr_repeat", "htd_period",
                     "max_gap", "overload_hold"):
            v = getattr(self, name)
            if not (v > 0 and math.isfinite(v)):
                raise ConfigError(f"{name} = {v!r} s: must be > 0")
        if self.alerts not in ("ALR", "ALF", "both"):
            raise ConfigError(f"alerts {self.alerts!r}: accepted ALR, ALF, both")
        if len(self.talker_out) != 2 or not self.talker_out.isalnum():
            raise ConfigError(f"talker {self.talker_out!r}: two letters or digits")

    @property
    def dt(self) -> float:
        """Tick period (s): the autopilot's sample time."""
        return 1.0 / self.rate_hz
