"""NMEA 0183 sentences of a heading control system: pure parse and generate, no sockets.

Framing, checksum and header are checked here (so every rejection has a named reason); the
fields are decoded and encoded with **pynmeagps** (``NMEAReader.parse``, ``NMEAMessage``), then
checked for meaning (finite, in range, status flags).  SI and radians come out of
:func:`parse` and go into the generators; degrees, deg/min and knots exist only on the wire.

Sentences in (to the pilot): heading ``HDT`` (true), ``HDG``/``HDM`` (magnetic), ``THS``;
rate of turn ``ROT``; rudder angle ``RSA``; speed ``VHW``/``RMC``; heading/track control
command ``HTC``; alarm acknowledgement ``ACK`` (0183 v3) or ``ACN`` (v4, command ``A``).
Sentences out (from the pilot): rudder order ``ROR``, heading/track control data ``HTD``,
alarms ``ALR`` (0183 v3) and/or alerts ``ALF`` (v4 / IEC 61162-1 ed. 5).  The simulated
ship sends ``HDT``, ``HDG``, ``ROT``, ``RSA``, ``VHW`` and reads ``ROR``.  pynmeagps has every
one of these; nothing is hand-decoded beyond the frame.

Sign conventions (IEC 61162-1): ROT, RSA and ROR are negative when the bow turns to port,
which is the package's convention (positive rudder, positive starboard yaw rate).
"""
from __future__ import annotations

import math
import operator
import re
from collections.abc import Collection
from functools import reduce
from typing import Any, NamedTuple

from pynmeagps import GET, NMEAMessage, NMEAReader

from ..errors import DataError
from ..units import DEG, KNOT, TWO_PI

#: NMEA 0183 says 82 characters including ``$`` and CR LF; we accept a little more
MAX_LEN = 96

#: reasons a line is rejected (``unsupported`` is a well-formed sentence we do not use)
REASONS = ("overlong", "framing", "checksum", "talker", "field", "unsupported")

#: sentence identifiers this module decodes
SUPPORTED = frozenset({"HDT", "HDG", "HDM", "THS", "ROT", "RSA", "ROR", "VHW", "RMC", "HTC",
                       "HTD", "ALR", "ALF", "ACK", "ACN"})

_HEX = frozenset(b"0123456789ABCDEFabcdef")
_ADDR = frozenset(b"ABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789")
_RATE_UNIT = DEG / 60.0  # rad/s in one deg/min


class NMEAError(DataError):
    """A line that is not a usable sentence; ``reason`` is one of :data:`REASONS`."""

    def __init__(self, reason: str, message: str) -> None:
        super().__init__(message)
        self.reason = reason


class Heading(NamedTuple):
    """``psi`` (rad, [0, 2 pi)) or None when the sensor flags the value invalid/empty.

    ``reference`` is ``'T'`` (true) or ``'M'`` (magnetic: HDM, or HDG without variation).
    """
    talker: str
    msg_id: str
    psi: float | None
    reference: str


class RateOfTurn(NamedTuple):
    talker: str
    r: float | None  #: rad/s, None when invalid
    valid: bool


class RudderAngle(NamedTuple):
    talker: str
    delta: float | None  #: rad, starboard (or single) rudder; None when invalid
    valid: bool


class RudderOrder(NamedTuple):
    talker: str
    delta_c: float | None  #: rad, starboard (or single) rudder order
    valid: bool


class Speed(NamedTuple):
    talker: str
    msg_id: str
    u: float | None  #: m/s
    through_water: bool


class HeadingControl(NamedTuple):
    """HTC (command, ``status == 'C'``) or HTD (data).  Angles in rad, rates in rad/s."""
    talker: str
    msg_id: str
    override: bool | None
    rudder_angle: float | None
    steer_mode: str  #: M manual, S stand-alone, H heading control, T track, R rudder control
    turn_mode: str  #: R radius, T turn rate, N not controlled
    rudder_limit: float | None
    off_heading_limit: float | None
    turn_radius_nm: float | None
    turn_rate: float | None
    heading: float | None  #: commanded heading to steer
    heading_ref: str
    status: str  #: 'C' command, 'R' reflects the current status
    vessel_heading: float | None = None  #: HTD only
    rudder_status: str = ""  #: HTD only: 'V' when the rudder limit is reached
    off_heading_status: str = ""  #: HTD only: 'V' when the off-heading limit is exceeded


class Alarm(NamedTuple):
    talker: str
    number: str
    active: bool
    acknowledged: bool
    text: str


class AlertState(NamedTuple):
    """ALF: an alert of IEC 61162-1 ed. 5 (state V/A/U/N, priority E/A/W/C)."""
    talker: str
    number: str
    state: str
    priority: str
    revision: int
    escalation: int
    text: str


class AlarmAck(NamedTuple):
    talker: str
    number: str


#: characters with a meaning in NMEA 0183 framing (IEC 61162-1 reserved characters)
RESERVED = frozenset("$*,!\\^~")
_UNSAFE = re.compile(r"[^\x20-\x7e]|[$*,!\\^~]")
_NON_PRINTABLE = re.compile(rb"[^\x20-\x7e]")


# ------------------------------------------------------------------ framing and checksum
def _xor(body: bytes) -> int:
    return reduce(operator.xor, body, 0)


def checksum(body: str) -> str:
    """XOR of the characters between ``$`` and ``*``, two upper-case hex digits."""
    return f"{_xor(body.encode('ascii')):02X}"


def text_field(text: str) -> str:
    """``text`` made safe for one field: every reserved character (``$ * , ! \\ ^ ~``) and
    every character outside printable ASCII becomes a space."""
    return _UNSAFE.sub(" ", text)


def frame(body: str) -> bytes:
    """``$body*CS\\r\\n`` as bytes."""
    return f"${body}*{checksum(body)}\r\n".encode("ascii")


def split(line: bytes | str, talkers: Collection[str] | None = None) -> tuple[str, str, bytes]:
    """Check length, framing, checksum and header; return ``(talker, msg_id, clean_line)``.

    Raises :class:`NMEAError` (reason ``overlong``, ``framing``, ``checksum``, ``talker`` or
    ``unsupported``).  ``talkers``: accepted talker IDs (None: any).  Well-formed sentences
    we do not use - encapsulated ones (``!AIVDM``, ``!AIVDO``), proprietary ``$P...`` ones with
    any address length, and unknown identifiers - are ``unsupported``, not framing errors.
    """
    if isinstance(line, str):
        line = line.encode("latin-1", "replace")
    s = line.strip(b"\r\n \t\x00")
    if len(s) > MAX_LEN:
        raise NMEAError("overlong", f"sentence of {len(s)} characters (> {MAX_LEN})")
    if len(s) < 10 or s[:1] not in (b"$", b"!"):
        raise NMEAError("framing", "no '$' or '!' start or too short")
    star = len(s) - 3
    if s[star:star + 1] != b"*" or s[-2] not in _HEX or s[-1] not in _HEX:
        raise NMEAError("framing", "no '*hh' checksum at the end")
    body = s[1:star]
    if _NON_PRINTABLE.search(body):
        raise NMEAError("framing", "non-printable character")
    c = _xor(body)
    if c != int(s[-2:], 16):
        raise NMEAError("checksum", f"checksum {s[-2:].decode()} should be {c:02X}")
    if s[:1] == b"!" or body[:1] == b"P":  # encapsulation or proprietary: never ours
        addr = body.split(b",", 1)[0]
        if not (2 <= len(addr) <= 9 and all(ch in _ADDR for ch in addr) and b"," in body):
            raise NMEAError("framing", "bad address field")
        raise NMEAError("unsupported", f"sentence {addr.decode()} not used")
    head = body[:6]
    if len(head) < 6 or head[5:6] != b"," or not all(ch in _ADDR for ch in head[:5]):
        raise NMEAError("framing", "bad address field")
    talker, msg_id = head[:2].decode(), head[2:5].decode()
    if msg_id not in SUPPORTED:
        raise NMEAError("unsupported", f"sentence {msg_id} not used")
    if talkers is not None and talker not in talkers:
        raise NMEAError("talker", f"talker {talker} not accepted")
    return talker, msg_id, s + b"\r\n"


# ------------------------------------------------------------------ decoding
def _num(v: Any, lo: float = -math.inf, hi: float = math.inf,
         what: str = "field") -> float | None:
    """A pynmeagps numeric field -> float or None (empty); out of range -> NMEAError."""
    if v == "" or v is None:
        return None
    if isinstance(v, str):
        raise NMEAError("field", f"{what}: {v!r} not a number")
    x = float(v)
    if not (lo <= x <= hi):  # also rejects nan and inf
        raise NMEAError("field", f"{what} = {x!r} out of [{lo}, {hi}]")
    return x


def _ch(v: Any) -> str:
    return v if isinstance(v, str) else ""


def _hdg_rad(x: float | None) -> float | None:
    return None if x is None else (x % 360.0) * DEG


def _signed_angle(m: Any, field: str, status_field: str,
                  what: str) -> tuple[float | None, bool]:
    x = _num(getattr(m, field, ""), -90.0, 90.0, what)
    if x is None or _ch(getattr(m, status_field, "")) != "A":
        return None, False
    return x * DEG, True


def parse(line: bytes | str, talkers: Collection[str] | None = None) -> Any:
    """Decode one line into a sentence tuple (SI units).

    Parameters
    ----------
    line : bytes or str
        One sentence, with or without CR LF.
    talkers : set of str or None
        Talker IDs accepted (None: any).

    Raises
    ------
    NMEAError
        With ``reason`` in :data:`REASONS`; never any other exception.
    """
    talker, mid, clean = split(line, talkers)
    try:
        m = NMEAReader.parse(clean, msgmode=GET, validate=0)
        if m is None:
            raise NMEAError("field", "not decoded")
        return _DECODERS[mid](talker, mid, m)
    except NMEAError:
        raise
    except Exception as e:  # pynmeagps raises several types on bad field contents
        raise NMEAError("field", f"{mid}: {type(e).__name__}: {e}") from None


def _d_hdt(t: str, mid: str, m: Any) -> Heading:
    return Heading(t, mid, _hdg_rad(_num(m.headingT, 0.0, 360.0, "heading")), "T")


def _d_hdm(t: str, mid: str, m: Any) -> Heading:
    return Heading(t, mid, _hdg_rad(_num(m.headingM, 0.0, 360.0, "heading")), "M")


def _d_hdg(t: str, mid: str, m: Any) -> Heading:
    h = _num(m.headingM, 0.0, 360.0, "heading")
    dev = _num(m.deviation, 0.0, 180.0, "deviation")
    var = _num(m.variation, 0.0, 180.0, "variation")
    if h is None:
        return Heading(t, mid, None, "M")
    if dev is not None:
        h += dev if _ch(m.deviationEW) != "W" else -dev
    if var is None:
        return Heading(t, mid, _hdg_rad(h), "M")
    h += var if _ch(m.variationEW) != "W" else -var
    return Heading(t, mid, _hdg_rad(h), "T")


def _d_ths(t: str, mid: str, m: Any) -> Heading:
    h = _num(m.headt, 0.0, 360.0, "heading")
    ok = _ch(m.mi) in ("A", "E", "M", "S")
    return Heading(t, mid, _hdg_rad(h) if ok else None, "T")


def _d_rot(t: str, mid: str, m: Any) -> RateOfTurn:
    x = _num(m.rot, -9999.0, 9999.0, "rate of turn")
    if x is None or _ch(m.valid) != "A":
        return RateOfTurn(t, None, False)
    return RateOfTurn(t, x * _RATE_UNIT, True)


def _d_rsa(t: str, mid: str, m: Any) -> RudderAngle:
    return RudderAngle(t, *_signed_angle(m, "stbdangle", "stbdstatus", "rudder angle"))


def _d_ror(t: str, mid: str, m: Any) -> RudderOrder:
    return RudderOrder(t, *_signed_angle(m, "stbdrudderorder", "stbdrudderstatus", "rudder order"))


def _d_vhw(t: str, mid: str, m: Any) -> Speed:
    v = _num(m.spdN, 0.0, 100.0, "speed")
    if v is None:
        k = _num(m.spdK, 0.0, 200.0, "speed")
        v = None if k is None else k / 1.852
    return Speed(t, mid, None if v is None else v * KNOT, True)


def _d_rmc(t: str, mid: str, m: Any) -> Speed:
    v = _num(m.spd, 0.0, 100.0, "speed")
    ok = _ch(m.status) == "A"
    return Speed(t, mid, v * KNOT if ok and v is not None else None, False)


def _d_htx(t: str, mid: str, m: Any) -> HeadingControl:
    g = lambda f: getattr(m, f, "")
    ov = _ch(g("override"))
    rud = _num(g("cmdrudderang"), 0.0, 90.0, "rudder angle")
    if rud is not None and _ch(g("cmdrudderdir")) == "L":
        rud = -rud
    rate = _num(g("cmdturnrate"), 0.0, 3600.0, "turn rate")
    hd = _num(g("cmdheading"), 0.0, 360.0, "heading")
    lim = _num(g("cmdrudderlimit"), 0.0, 90.0, "rudder limit")
    ohl = _num(g("cmdoffheadinglimit"), 0.0, 180.0, "off-heading limit")
    extra: dict[str, Any] = {}
    if mid == "HTD":
        extra = dict(vessel_heading=_hdg_rad(_num(g("vesselheading"), 0.0, 360.0, "heading")),
                     rudder_status=_ch(g("rudderstatus")),
                     off_heading_status=_ch(g("offheadingstatus")))
    return HeadingControl(
        t, mid, None if ov not in ("A", "V") else ov == "A",
        None if rud is None else rud * DEG, _ch(g("steermode")), _ch(g("turnmode")),
        None if lim is None else lim * DEG, None if ohl is None else ohl * DEG,
        _num(g("cmdturnradius"), 0.0, 100.0, "turn radius"),
        None if rate is None else rate * _RATE_UNIT, _hdg_rad(hd), _ch(g("headingref")),
        _ch(g("status")), **extra)


def _d_alr(t: str, mid: str, m: Any) -> Alarm:
    return Alarm(t, str(m.alarmnum), _ch(m.alarmcond) == "A", _ch(m.alarmstate) == "A",
                 str(m.alarmtext))


def _d_alf(t: str, mid: str, m: Any) -> AlertState:
    rev = str(m.revisionctr)
    esc = str(m.escalationctr)
    return AlertState(t, str(m.alertid), _ch(m.alertstate), _ch(m.alertpriority),
                      int(rev) if rev.isdigit() else 0, int(esc) if esc.isdigit() else 0,
                      str(m.alerttxt))


def _d_ack(t: str, mid: str, m: Any) -> AlarmAck:
    if mid == "ACN":
        if _ch(m.alertcmd) != "A":
            raise NMEAError("unsupported", f"ACN command {m.alertcmd!r} not used")
        return AlarmAck(t, str(m.alertid))
    return AlarmAck(t, str(m.alarmid))


_DECODERS = {"HDT": _d_hdt, "HDM": _d_hdm, "HDG": _d_hdg, "THS": _d_ths, "ROT": _d_rot,
             "RSA": _d_rsa, "ROR": _d_ror, "VHW": _d_vhw, "RMC": _d_rmc, "HTC": _d_htx,
             "HTD": _d_htx, "ALR": _d_alr, "ALF": _d_alf, "ACK": _d_ack, "ACN": _d_ack}


# ------------------------------------------------------------------ generation
def _f(x: float, nd: int) -> float:
    """Rounded float without a negative zero (pynmeagps writes ``str(float)``)."""
    return round(x, nd) + 0.0


def _hdeg(psi: float) -> float:
    return _f((psi % TWO_PI) / DEG, 2) % 360.0


def _opt(x: float | None, scale: float, nd: int) -> float | str:
    return "" if x is None else _f(x / scale, nd)


def _msg(talker: str, mid: str, **kw: object) -> bytes:
    """The one place sentences are built: every text field passes :func:`text_field`."""
    kw = {k: text_field(v) if isinstance(v, str) else v for k, v in kw.items()}
    return NMEAMessage(text_field(talker), mid, GET, **kw).serialize()


def hdt(psi: float, talker: str = "HE") -> bytes:
    """True heading ``psi`` (rad)."""
    return _msg(talker, "HDT", headingT=_hdeg(psi), headingTu="T")


def hdm(psi_m: float, talker: str = "HC") -> bytes:
    """Magnetic heading (rad)."""
    return _msg(talker, "HDM", headingM=_hdeg(psi_m), headingMag="M")


def hdg(psi_sensor: float, variation: float | None = None, deviation: float | None = None,
        talker: str = "HC") -> bytes:
    """Magnetic sensor heading (rad) with deviation and variation (rad, east positive)."""
    ew = lambda x: "" if x is None else ("E" if x >= 0 else "W")
    return _msg(talker, "HDG", headingM=_hdeg(psi_sensor),
                deviation=_opt(None if deviation is None else abs(deviation), DEG, 2),
                deviationEW=ew(deviation),
                variation=_opt(None if variation is None else abs(variation), DEG, 2),
                variationEW=ew(variation))


def rot(r: float | None, talker: str = "TI") -> bytes:
    """Rate of turn ``r`` (rad/s; None: invalid) in deg/min."""
    return _msg(talker, "ROT", rot=_opt(r, _RATE_UNIT, 2), valid="V" if r is None else "A")


def rsa(delta: float | None, talker: str = "II") -> bytes:
    """Rudder angle (rad; None: invalid), single rudder in the starboard field."""
    return _msg(talker, "RSA", stbdangle=_opt(delta, DEG, 2),
                stbdstatus="V" if delta is None else "A", portangle="", portstatus="")


def ror(delta_c: float, talker: str = "AG", location: str = "B") -> bytes:
    """Rudder order (rad), single rudder; ``location``: B bridge, P port wing, S stbd wing..."""
    return _msg(talker, "ROR", stbdrudderorder=_f(delta_c / DEG, 2), stbdrudderstatus="A",
                portrudderorder="", portrudderstatus="", operatinglocind=location)


def vhw(u: float, psi: float | None = None, talker: str = "VW") -> bytes:
    """Speed through water (m/s), heading (rad) if known."""
    return _msg(talker, "VHW", hdgT=_opt(None if psi is None else psi % TWO_PI, DEG, 1),
                hgdTu="T", hdgM="", hgdMu="M", spdN=_f(u / KNOT, 2), spdNu="N",
                spdK=_f(u / KNOT * 1.852, 2), spdKu="K")


def _htx(mid: str, talker: str, steer_mode: str, heading: float | None, override: bool = False,
         rudder_angle: float | None = None, turn_mode: str = "N",
         rudder_limit: float | None = None, off_heading_limit: float | None = None,
         turn_rate: float | None = None, status: str = "C", **extra: Any) -> bytes:
    kw = dict(override="A" if override else "V",
              cmdrudderang=_opt(None if rudder_angle is None else abs(rudder_angle), DEG, 1),
              cmdrudderdir="" if rudder_angle is None else ("L" if rudder_angle < 0 else "R"),
              steermode=steer_mode, turnmode=turn_mode,
              cmdrudderlimit=_opt(rudder_limit, DEG, 1),
              cmdoffheadinglimit=_opt(off_heading_limit, DEG, 1), cmdturnradius="",
              cmdturnrate=_opt(turn_rate, _RATE_UNIT, 1),
              cmdheading="" if heading is None else _hdeg(heading), cmdofftracklimit="",
              cmdtrack="", headingref="T", **extra)
    if mid == "HTC":
        kw["status"] = status
    return _msg(talker, mid, **kw)


def htc(heading: float | None, steer_mode: str = "H", talker: str = "II", **kw: Any) -> bytes:
    """Heading/track control command (rad inputs): ``steer_mode`` H heading, M manual, R rudder."""
    return _htx("HTC", talker, steer_mode, heading, **kw)


def htd(heading: float | None, steer_mode: str, vessel_heading: float | None,
        rudder_at_limit: bool = False, off_heading: bool = False, talker: str = "AG",
        **kw: Any) -> bytes:
    """Heading/track control data (the pilot's status), ``'V'`` flags a reached limit."""
    return _htx("HTD", talker, steer_mode, heading, rudderstatus="V" if rudder_at_limit else "A",
                offheadingstatus="V" if off_heading else "A", offtrackstatus="",
                vesselheading="" if vessel_heading is None else _hdeg(vessel_heading), **kw)


def alr(number: str, active: bool, acknowledged: bool, text: str, t_utc_s: float | None = None,
        talker: str = "AG") -> bytes:
    """Alarm state.  ``t_utc_s``: seconds since midnight UTC (None: empty time field)."""
    from datetime import time as _time
    tm: str | _time = ""
    if t_utc_s is not None:
        s = int(t_utc_s) % 86400
        tm = _time(s // 3600, (s // 60) % 60, s % 60)
    return _msg(talker, "ALR", timealarmchange=tm, alarmnum=number,
                alarmcond="A" if active else "V", alarmstate="A" if acknowledged else "V",
                alarmtext=text[:40])


def alf(number: str, state: str, priority: str, text: str, revision: int = 1,
        escalation: int = 0, category: str = "B", talker: str = "AG") -> bytes:
    """IEC 61162-1 (ed. 5) alert sentence, one sentence per alert (text <= 16 characters is
    the standard's short text; longer is cut).

    ``state``: ``V`` active-unacknowledged, ``A`` active-acknowledged, ``U`` rectified-
    unacknowledged, ``N`` normal.  ``priority``: ``E`` emergency, ``A`` alarm, ``W`` warning,
    ``C`` caution.  ``revision`` 1..99 counts the changes of the alert, ``escalation`` 0..9.
    """
    return _msg(talker, "ALF", numSen=1, senNum=1, seqmid="", timelastchange="",
                alertcat=category, alertpriority=priority, alertstate=state, mfrcode="",
                alertid=number, alertinst="1", revisionctr=str((revision - 1) % 99 + 1),
                escalationctr=str(min(escalation, 9)), alerttxt=text[:16])


def ack(number: str, talker: str = "II") -> bytes:
    """Acknowledge alarm ``number`` (0183 v3 ACK)."""
    return _msg(talker, "ACK", alarmid=number)
