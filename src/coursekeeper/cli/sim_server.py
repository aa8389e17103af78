"""``coursekeeper sim-server``: a simulated ship on NMEA 0183, for software-in-the-loop tests."""
from __future__ import annotations

import sys

from ..errors import ConfigError
from ..units import DEG
from .common import float_in, int_in


def _has_seaway() -> bool:
    try:
        from ..environment import seaway, waves  # noqa: F401
        return True
    except ImportError:
        return False


def register(sub):
    p = sub.add_parser(
        "sim-server", help="simulated ship on NMEA 0183 (sends HDT HDG ROT RSA VHW, obeys ROR)",
        description="Run a built-in ship model in real time (or --time-factor times faster) on "
                    "an NMEA 0183 transport: it sends heading (HDT, and HDG from a magnetic "
                    "compass), rate of turn (ROT), rudder angle (RSA) and speed (VHW) at --rate "
                    "and obeys rudder orders (ROR).  Stops after --duration (ship seconds) or "
                    "on Ctrl-C.")
    p.add_argument("--ship", required=True, help="built-in ship name or ship .toml file")
    p.add_argument("--listen", required=True, metavar="ADDRESS",
                   help="e.g. udp-listen://127.0.0.1:10110 (udp:// is taken as udp-listen: it "
                        "answers the first peer heard, or ?send=HOST:PORT), "
                        "tcp-listen://127.0.0.1:10110, serial:///dev/ttyUSB0?baud=38400")
    p.add_argument("--rate", type=float_in(0.0, 100.0, "--rate", lo_open=True), default=10.0,
                   metavar="HZ", help="sentence rate in ship time (default 10)")
    p.add_argument("--time-factor", type=float_in(0.0, 100.0, "--time-factor", lo_open=True),
                   default=1.0, metavar="X", help="ship seconds per wall second (default 1)")
    p.add_argument("--duration", type=float_in(0.0, 1e7, "--duration", lo_open=True),
                   metavar="S", help="stop after S ship seconds (default: run until Ctrl-C)")
    p.add_argument("--heading", type=float_in(-360, 360, "--heading"), default=0.0,
                   metavar="DEG", help="initial heading (deg)")
    p.add_argument("--heading-noise", type=float_in(0.0, 10.0, "--heading-noise"), default=0.05,
                   metavar="DEG", help="gyro noise sigma (deg, default 0.05)")
    p.add_argument("--variation", type=float_in(-90, 90, "--variation"), default=2.0,
                   metavar="DEG", help="magnetic variation sent in HDG (deg east, default 2)")
    p.add_argument("--compass-error", type=float_in(-180, 180, "--compass-error"), default=0.0,
                   metavar="DEG", help="error of the simulated magnetic compass (deg)")
    p.add_argument("--no-compass", action="store_true", help="do not send HDG")
    p.add_argument("--fault", action="append", default=[], metavar="KIND@T0:DUR",
                   help="fault: heading cut, freeze, invalid, jump:DEG, cut-all (all sentences), "
                        "rudder-stuck (orders ignored) from T0 for DUR ship seconds, e.g. "
                        "cut@30:5; repeatable")
    if _has_seaway():
        p.add_argument("--sea-state", type=int_in(0, 9, "--sea-state"), default=0, metavar="N",
                       help="WMO sea state 0..9: wave yaw on the sensors (coursekeeper.environment)")
        p.add_argument("--wave-dir", type=float_in(-360, 360, "--wave-dir"), default=45.0,
                       metavar="DEG", help="direction the waves come from (deg, default 45)")
    p.add_argument("--wait-client", type=float_in(0.0, 3600, "--wait-client", lo_open=True),
                   metavar="S", help="start the ship's clock when the first client shows up "
                   "(give up after S wall seconds); default: start at once")
    p.add_argument("--seed", type=int_in(0, 2 ** 31 - 1, "--seed"), default=0)
    p.add_argument("--log", metavar="FILE.csv", help="write the true ship state at each send")
    p.add_argument("--status-every", type=float_in(0.0, 1e6, "--status-every"), default=0.0,
                   metavar="S", help="print a status line every S ship seconds (0: never)")
    p.set_defaults(func=run)


def _disturbance(ship, args, psi0):
    ss = getattr(args, "sea_state", 0)
    if not ss:
        return None
    from ..environment.seaway import Seaway
    from ..environment.waves import WaveField
    return Seaway(ship, waves=WaveField.from_sea_state(ss, dir_from=args.wave_dir * DEG),
                  course=psi0)


def run(args) -> int:
    from ..helm.simship import Fault, SimShip, serve, wait_for_client
    from ..helm.transports import open_transport, parse_address
    from ..models import get_ship

    ship = get_ship(args.ship)
    addr = args.listen
    if addr.startswith("udp://"):
        addr = "udp-listen://" + addr[len("udp://"):]
    a = parse_address(addr)
    if a.scheme in ("tcp",):
        raise ConfigError(f"--listen {args.listen}: a server listens: use tcp-listen:// or "
                          "udp-listen://")
    faults = [Fault.parse(f) for f in args.fault]
    psi0 = args.heading * DEG
    sim = SimShip(ship, psi0=psi0, heading_sigma=args.heading_noise * DEG,
                  variation=args.variation * DEG, compass_error=args.compass_error * DEG,
                  disturbance=_disturbance(ship, args, psi0), faults=faults, seed=args.seed,
                  send_compass=not args.no_compass)
    tr = open_transport(a)
    print(f"sim-server: ship {ship.name} on {addr}, {args.rate:g} Hz, x{args.time_factor:g}",
          file=sys.stderr, flush=True)
    try:
        if args.wait_client:
            for ln in wait_for_client(tr, args.wait_client):
                sim.handle(ln)
        serve(sim, tr, args.rate, args.time_factor, args.duration, args.log,
                       args.status_every)
    except KeyboardInterrupt:
        pass
    finally:
        tr.close()
    print(f"sim-server: stopped at t = {sim.t:.1f} s, heading {sim.psi / DEG:.2f} deg, "
          f"{sim.n_orders} orders obeyed", file=sys.stderr, flush=True)
    return 0
