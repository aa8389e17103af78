"""The pieces every helm link shares: the :class:`Transport` base class (the interface the
loop drives, see :mod:`coursekeeper.helm.transports`), the :class:`Address` it was opened on,
the reconnect period and the quiet logger for network libraries.  A module of its own so that
the transports (UDP, TCP, serial in :mod:`~coursekeeper.helm.transports`, Signal K in
:mod:`~coursekeeper.helm.signalk`) stand on it without importing one another both ways."""
from __future__ import annotations

import logging
import time
from typing import Any, Callable, NamedTuple

RETRY_S = 1.0  #: s between reconnect / reopen attempts

Clock = Callable[[], float]


class _Counted(logging.Handler):
    """Counts the records of a library's logger instead of printing them (see
    :func:`quiet_logger`); :attr:`last` keeps the last message."""

    def __init__(self, counts: dict, key: str):
        super().__init__(logging.WARNING)
        self.counts, self.key = counts, key
        self.last = ""

    def emit(self, record: logging.LogRecord) -> None:
        self.counts[self.key] = self.counts.get(self.key, 0) + 1
        self.last = record.getMessage()[:200]


def quiet_logger(name: str, counts: dict, key: str) -> logging.Logger:
    """A logger for a network library's own reports (websockets' "keepalive ping failed",
    aiohttp's "Error handling request", each with a traceback): warnings and errors are
    counted in ``counts[key]`` (the last message in the handler's ``last``), nothing is
    printed - the pilot says a link's state in :attr:`Transport.link`, never as a
    traceback on stderr.  A fresh logger per ``counts``."""
    log = logging.getLogger(f"{name}.{id(counts):x}")
    log.propagate = False
    log.setLevel(logging.WARNING)
    log.handlers[:] = [_Counted(counts, key)]
    return log


class Address(NamedTuple):
    scheme: str
    host: str
    port: int
    path: str
    params: dict


class Transport:
    """Base class; see the module docstring."""

    def __init__(self, address: Address, clock: Clock = time.monotonic):
        self.address = address
        self.clock = clock
        self.stats = {"rx_bytes": 0, "tx_bytes": 0, "tx_errors": 0, "rx_errors": 0,
                      "dropped": 0, "connects": 0, "refused": 0, "reopens": 0}
        #: the link's state in words, for the status line and the summary
        self.link = "open"

    def filenos(self) -> list[int]:
        raise NotImplementedError

    def poll(self) -> list[bytes]:
        raise NotImplementedError

    def send(self, data: bytes) -> None:
        raise NotImplementedError

    @property
    def connected(self) -> bool:
        return True

    @property
    def peer_seen(self) -> bool:
        """A peer has shown up (a TCP client connected, a datagram was accepted)."""
        return self.connected

    @property
    def local_address(self) -> Any:
        """The socket address we are bound to (None where there is none)."""
        return None

    def close(self) -> None:
        pass

    def __enter__(self) -> "Transport":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
