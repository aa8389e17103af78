"""Simulation results: named signals with SI units and metadata; CSV (for people) and NPZ (SI);
JSON for results of any kind (:func:`to_json`, :func:`write_json`).

Like python-control's ``TimeResponseData``: ``res["psi"]`` is an array (rad); ``res.t`` the
time (s); ``res.units["psi"] == "rad"``.  In batch mode every signal has shape
``(n_runs, n_t)`` and ``res.seeds`` names the runs.
"""
from __future__ import annotations

import csv
import io
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .errors import DataError
from .units import DEG, KNOT, wrap_2pi

#: How a SI unit is shown to people: (factor to divide by, suffix of the column name)
_PEOPLE = {"rad": (DEG, "_deg"), "rad/s": (DEG, "_deg_s"), "m/s": (1.0, "_m_s"), "m": (1.0, "_m"),
           "s": (1.0, "_s"), "rad/s^2": (DEG, "_deg_s2"), "-": (1.0, "")}

#: Signals whose degrees are shown as compass headings in [0, 360): the ship's heading, set
#: course, measured heading and any autopilot signal that is a heading (``ap.psi_d``, the
#: reference model's desired heading).  Every other angle (rudder, errors, wave yaw) is signed.
_HEADINGS = ("psi", "psi_set", "psi_m")
_HEADING_SUFFIXES = ("psi_d", "psi_ref", "psi_hat")

#: samples converted and written per block by :meth:`SimResult.to_csv`
CSV_ROWS = 16_384

#: How a missing value (NaN) is written: JSON ``null``; text, Markdown and CSV for people
#: ``n/a`` (pandas and numpy.genfromtxt read it as NaN; :func:`load_csv` too).
MISSING = "n/a"


def _clean(o: Any) -> Any:
    if isinstance(o, dict):
        return {str(k): _clean(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_clean(v) for v in o]
    if isinstance(o, np.ndarray):
        return _clean(o.tolist())
    if isinstance(o, (np.floating, float)):
        f = float(o)
        return f if math.isfinite(f) else None
    if isinstance(o, (np.integer,)):
        return int(o)
    if isinstance(o, (np.bool_,)):
        return bool(o)
    if isinstance(o, complex):
        return [o.real, o.imag]
    return o


def to_json(obj: Any) -> str:
    """JSON text of ``obj`` (indent 2); numpy types converted, NaN/inf written as ``null``.

    Returns
    -------
    str

    Examples
    --------
    >>> print(to_json({"J": np.float64(0.5), "settling_s": float("nan"), "n": np.arange(2)}))
    {
      "J": 0.5,
      "settling_s": null,
      "n": [
        0,
        1
      ]
    }
    """
    return json.dumps(_clean(obj), indent=2, allow_nan=False)


def write_json(path: str | Path, obj: Any) -> Path:
    """Write ``obj`` as JSON (:func:`to_json`) to ``path``; returns the path."""
    path = Path(path)
    path.write_text(to_json(obj) + "\n")
    return path


def is_heading(name: str) -> bool:
    """True if signal ``name`` is a heading (shown in [0, 360) deg in files for people).

    Returns
    -------
    bool

    Examples
    --------
    >>> [is_heading(n) for n in ("psi", "psi_m", "ap.psi_d", "delta", "ap.e")]
    [True, True, True, False, False]
    """
    base = name.rsplit(".", 1)[-1]
    return name in _HEADINGS or base in _HEADINGS[:1] or base.endswith(_HEADING_SUFFIXES)


def fmt(v: Any, spec: str = ".4g") -> str:
    """A number for people; ``None`` and NaN as :data:`MISSING` (never ``nan`` or ``None``).

    Returns
    -------
    str

    Examples
    --------
    >>> fmt(61.099999999999994), fmt(float("nan")), fmt(None), fmt(3.0, "d"), fmt("pid")
    ('61.1', 'n/a', 'n/a', '3', 'pid')
    """
    if v is None:
        return MISSING
    try:
        f = float(v)
    except (TypeError, ValueError):
        return str(v)
    if f != f:
        return MISSING
    return format(int(v) if spec.endswith("d") else f, spec)


#: SI metadata keys -> (factor to divide by, key for people); nested tables keep their names
_META_PEOPLE = {
    "duration": (1.0, "duration_s"), "dt": (1.0, "dt_s"), "psi0": (DEG, "psi0_deg"),
    "r0": (DEG, "r0_deg_s"), "u0": (KNOT, "u0_kn"), "delta0": (DEG, "delta0_deg"),
    "U0": (KNOT, "U0_kn"), "delta_max": (DEG, "delta_max_deg"),
    "delta_rate_max": (DEG, "delta_rate_max_deg_s"), "T_delta": (1.0, "T_delta_s"),
    "dead_band": (DEG, "dead_band_deg"), "period": (1.0, "period_s"),
}
_SENSOR_PEOPLE = {"heading_sensor": "_deg", "rate_sensor": "_deg_s"}
_ENV_NAMES = (("delta_w_deg", DEG), ("current_north_m_s", 1.0), ("current_east_m_s", 1.0),
              ("X_w_N", 1.0), ("Y_w_N", 1.0), ("N_w_Nm", 1.0), ("psi_w_deg", DEG),
              ("r_w_deg_s", DEG))


def meta_for_people(meta: dict) -> dict:
    """A run's metadata (SI, radians) with degrees, knots and unit-suffixed keys.

    For ``metrics.json`` and other files people read; :class:`SimResult` keeps SI.  Course
    changes become ``[{"t_s", "psi_set_deg"}]``, sensors' ``sigma``/``bias``/``quantum``
    ``..._deg`` (heading) or ``..._deg_s`` (rate), the constant environment a named table.

    Returns
    -------
    dict

    Examples
    --------
    >>> meta_for_people({"U0": 7.716666666666667, "gear": {"delta_max": 35 * DEG}})
    {'U0_kn': 15.0, 'gear': {'delta_max_deg': 35.0}}
    """
    def conv(d: dict, unit: str | None = None) -> dict:
        out: dict[str, Any] = {}
        for k, v in d.items():
            if isinstance(v, dict):
                out[k] = conv(v, _SENSOR_PEOPLE.get(k))
            elif k == "course_changes" and isinstance(v, (list, tuple)):
                out[k] = [{"t_s": float(t), "psi_set_deg": float(wrap_2pi(p) / DEG)}
                          for t, p in v]
            elif k == "env" and isinstance(v, (list, tuple)) and len(v) == len(_ENV_NAMES):
                out["env"] = {n: round_for_people(float(x) / f) for (n, f), x in zip(_ENV_NAMES, v)}
            elif unit and k in ("sigma", "bias", "quantum"):
                out[k + unit] = round_for_people(v / DEG)
            elif k in _META_PEOPLE and (v is None or isinstance(v, (int, float))) \
                    and not isinstance(v, bool):
                f, name = _META_PEOPLE[k]
                out[name] = None if v is None else round_for_people(v / f)
            else:
                out[k] = v
        return out

    return conv(meta)


def round_for_people(x: float, digits: int = 12) -> float:
    """Round a value converted for people (deg, kn) to ``digits`` significant digits:
    30 deg, not 29.999999999999996 (the conversion's last-bit error, far below any
    measurement).

    Returns
    -------
    float

    Examples
    --------
    >>> (0.5235987755982988 / DEG), round_for_people(0.5235987755982988 / DEG)
    (29.999999999999996, 30.0)
    """
    return float(f"{x:.{digits}g}")


@dataclass(repr=False)
class SimResult:
    """A simulated run (or a batch of runs).

    Attributes
    ----------
    t : (n_t,) s
    signals : dict name -> array, shape ``(n_t,)`` or ``(n_runs, n_t)``, SI units
    units : dict name -> SI unit string (``rad``, ``rad/s``, ``m``, ``m/s``, ``-``)
    meta : dict
        Scenario, ship, autopilot, seed(s), package version; JSON-serialisable.
    """

    t: np.ndarray
    signals: dict
    units: dict
    meta: dict = field(default_factory=dict)

    def __repr__(self) -> str:
        """What the run was (ship, autopilot, seed or runs, kernel) and what it holds (duration,
        steps, samples, signal names), not the arrays.

        Examples
        --------
        >>> SimResult(np.arange(0.0, 10.01, 0.5), {"psi": np.zeros(21), "delta": np.zeros(21)},
        ...           {"psi": "rad", "delta": "rad"}, {"ship": "fuji", "autopilot": "pid",
        ...           "seed": 0, "scenario": {"duration": 10.0, "dt": 0.1}})
        ... # doctest: +NORMALIZE_WHITESPACE
        SimResult(ship='fuji', autopilot='pid', seed=0, duration=10 s, steps=100, dt=0.1 s,
                  samples=21, signals=[psi, delta])
        """
        m, sc = self.meta, self.meta.get("scenario") or {}
        parts = [f"{k}={m[k]!r}" for k in ("ship", "autopilot") if k in m]
        if self.batch:
            parts.append(f"runs={self.n_runs}")
        elif "seed" in m:
            parts.append(f"seed={m['seed']!r}")
        T = float(self.t[-1] - self.t[0]) if len(self.t) else 0.0
        parts.append(f"duration={T:.4g} s")
        if sc.get("dt"):
            parts.append(f"steps={int(round(T / sc['dt']))}, dt={sc['dt']:.4g} s")
        parts.append(f"samples={len(self.t)}")
        if "kernel" in m:
            parts.append(f"kernel={m['kernel']!r}")
        parts.append(f"signals=[{', '.join(self.signals)}]")
        return f"SimResult({', '.join(parts)})"

    def __getitem__(self, name):
        try:
            return self.signals[name]
        except KeyError:
            raise KeyError(f"no signal {name!r}; signals: {', '.join(self.signals)}") from None

    def __contains__(self, name):
        return name in self.signals

    @property
    def batch(self) -> bool:
        return np.ndim(self.signals["psi"]) == 2

    @property
    def n_runs(self) -> int:
        return np.shape(self.signals["psi"])[0] if self.batch else 1

    def run(self, i: int) -> "SimResult":
        """Member ``i`` of a batch, as a single-run result."""
        if not self.batch:
            raise IndexError("not a batch result")
        meta = dict(self.meta)
        if "seeds" in meta:
            meta["seed"] = meta["seeds"][i]
            del meta["seeds"]
        return SimResult(self.t, {k: v[i] for k, v in self.signals.items()}, dict(self.units), meta)

    # ---- people: CSV in degrees ------------------------------------------------------------
    def columns_for_people(self, rows: slice = slice(None)) -> tuple[list[str], list[np.ndarray]]:
        """Column names (with unit suffixes) and values in degrees/knots-free edge units (of
        the samples ``rows``)."""
        if self.batch:
            raise ValueError("CSV export is per run: use res.run(i)")
        names, cols = ["t_s"], [self.t[rows]]
        for k, v in self.signals.items():
            v = v[rows]
            unit = self.units.get(k, "-")
            f, suffix = _PEOPLE.get(unit, (1.0, ""))
            base = k.replace(".", "_")
            vals = v / f
            if unit == "rad" and is_heading(k):
                vals = wrap_2pi(v) / DEG
            names.append(base + suffix)
            cols.append(vals)
        return names, cols

    def to_csv(self, path: str | Path) -> Path:
        """Write a CSV for people: one row per logged step, degrees for angles.

        Headings (:func:`is_heading`) in [0, 360) deg, every other angle signed; a missing
        value as :data:`MISSING`.
        """
        path = Path(path)
        names, _ = self.columns_for_people(slice(0, 0))
        with open(path, "w", newline="") as fh:
            fh.write("# coursekeeper trajectory; meta: "
                     + json.dumps(self.meta, default=str) + "\n")
            w = csv.writer(fh)
            w.writerow(names)
            line = ",".join(["%.10g"] * len(names)) + "\r\n"   # csv.writer's line end
            for a in range(0, len(self.t), CSV_ROWS):   # in blocks: no copy of the whole log
                _, cols = self.columns_for_people(slice(a, a + CSV_ROWS))
                block = np.column_stack(cols)
                if np.isnan(block).any():
                    for row in block.tolist():
                        w.writerow([MISSING if x != x else f"{x:.10g}" for x in row])
                else:
                    fh.write("".join([line % tuple(r) for r in block.tolist()]))
        return path

    def decimated(self, max_samples: int) -> "SimResult":
        """This result on every ``k``-th sample (views, no copy), ``k`` the smallest step that
        leaves at most ``max_samples`` samples; itself if it has no more.  For figures of long
        runs: a line of 10^7 points costs matplotlib gigabytes and shows no more than 10^5."""
        n = len(self.t)
        if n <= max_samples:
            return self
        k = -(-n // max_samples)
        sig = {name: v[..., ::k] for name, v in self.signals.items()}
        return SimResult(self.t[::k], sig, dict(self.units), dict(self.meta, decimated=k))

    def to_npz(self, path: str | Path) -> Path:
        """Write every signal in SI, with units and metadata, to ``.npz``."""
        path = Path(path)
        arrays = {f"sig__{k}": v for k, v in self.signals.items()}
        np.savez_compressed(path, t=self.t, units=json.dumps(self.units),
                            meta=json.dumps(self.meta, default=str), **arrays)
        return path

    @classmethod
    def load(cls, path: str | Path) -> "SimResult":
        """Load a result written by :meth:`to_npz` or :meth:`to_csv`."""
        path = Path(path)
        if path.suffix == ".npz":
            try:
                with np.load(path, allow_pickle=False) as z:
                    sig = {k[5:]: z[k] for k in z.files if k.startswith("sig__")}
                    res = cls(z["t"], sig, json.loads(str(z["units"])),
                              json.loads(str(z["meta"])))
            except OSError as e:
                raise DataError(f"{path}: cannot read: {e.strerror or e}") from None
            except (ValueError, KeyError, EOFError, json.JSONDecodeError) as e:
                raise DataError(f"{path}: not a coursekeeper trajectory.npz ({e})") from None
            if not sig or any(np.shape(v)[-1:] != np.shape(res.t) for v in sig.values()):
                raise DataError(f"{path}: not a coursekeeper trajectory.npz (no signals on "
                                "the time axis t)")
            return res
        return load_csv(path)


def load_csv(path: str | Path) -> SimResult:
    """Read a trajectory CSV (``t_s`` plus columns with unit suffixes) back into SI.

    Returns
    -------
    SimResult
        The signals in SI (``psi_deg`` is read back as ``psi`` in rad) and the run's
        metadata from the file's ``# meta:`` line.

    Raises
    ------
    DataError
        Naming the file and line for any malformed row.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> f = pathlib.Path(tempfile.mkdtemp()) / "log.csv"
    >>> _ = f.write_text("t_s,psi_deg\\n0.0,90.0\\n0.1,91.0\\n")
    >>> res = load_csv(f)
    >>> res.t.tolist(), [round(float(p / DEG), 9) for p in res["psi"]]
    ([0.0, 0.1], [90.0, 91.0])
    """
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as e:
        raise DataError(f"{path}: cannot read: {e.strerror}") from None
    except UnicodeDecodeError:
        raise DataError(f"{path}: not a UTF-8 text file") from None
    meta, lines = {}, text.splitlines()
    start = 0
    while start < len(lines) and lines[start].startswith("#"):
        if "meta:" in lines[start]:
            try:
                meta = json.loads(lines[start].split("meta:", 1)[1])
            except json.JSONDecodeError:
                meta = {}
        start += 1
    rows = list(csv.reader(io.StringIO("\n".join(lines[start:]))))
    if not rows:
        raise DataError(f"{path}: no header line")
    header = [h.strip() for h in rows[0]]
    if "t_s" not in header:
        raise DataError(f"{path}:{start + 1}: header has no 't_s' column (got {header})")
    data = []
    for i, row in enumerate(rows[1:], start=start + 2):
        if not row or all(not c.strip() for c in row):
            continue
        if len(row) != len(header):
            raise DataError(f"{path}:{i}: {len(row)} fields, header has {len(header)}")
        try:
            data.append([_float_or_missing(c) for c in row])
        except ValueError:
            bad = next(c for c in row if not _isfloat(c))
            col = header[row.index(bad)]
            raise DataError(f"{path}:{i}: field {col!r} = {bad!r} is not a number") from None
    arr = np.array(data, dtype=float).reshape(-1, len(header))
    t = arr[:, header.index("t_s")]
    signals, units = {}, {}
    inverse = sorted(((suf, unit, f) for unit, (f, suf) in _PEOPLE.items() if suf),
                     key=lambda s: -len(s[0]))
    for j, h in enumerate(header):
        if h == "t_s":
            continue
        name, unit, f = h, "-", 1.0
        for suf, u, fac in inverse:
            if h.endswith(suf):
                name, unit, f = h[: -len(suf)], u, fac
                break
        signals[name] = arr[:, j] * f
        units[name] = unit
    if "psi" in signals and "psi_set" in signals:
        # headings were written in [0, 360); unwrap the true heading back to a continuous angle
        signals["psi"] = np.unwrap(signals["psi"])
    return SimResult(t, signals, units, meta)


def _float_or_missing(c: str) -> float:
    c = c.strip()
    return math.nan if c in (MISSING, "") else float(c)


def _isfloat(s):
    try:
        _float_or_missing(s)
        return True
    except ValueError:
        return False
