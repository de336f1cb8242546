"""A Dask distributed cluster for the scaling study (optional: ``pip install 'egg-toolkit[cluster]'``).

Dask's scheduler protocol deserialises with pickle and has no authentication: whoever can talk
to a scheduler can run code on its workers, and a scheduler (or something pretending to be one)
can run code here. :func:`connect` therefore only takes ``tls://`` addresses (encrypted and
authenticated with certificates from the Dask configuration, ``distributed.comm.tls``), or a
scheduler on this machine (``tcp://localhost``, ``127.0.0.1``, ``::1``; ``inproc://``), unless
the caller says ``allow_insecure=True``. dask and distributed are imported only here, on use.
"""

from __future__ import annotations

import ipaddress
from urllib.parse import urlsplit

from ..errors import EggError, EggValueError

INSTALL = "pip install 'egg-toolkit[cluster]'"
RISK = ("a Dask scheduler deserialises with pickle and has no authentication: over plain tcp:// "
        "anyone on the network who reaches it can run code on this machine and the workers")
LOCAL_HOSTS = ("localhost", "ip6-localhost")


def distributed_module():
    """The ``distributed`` package, or a one-line error naming the extra to install."""
    try:
        import distributed
    except ImportError:
        raise EggValueError(f"--scheduler needs the dask and distributed packages; {INSTALL}") from None
    return distributed


def is_local(host: str) -> bool:
    """True for a loopback host name or address."""
    if host.lower() in LOCAL_HOSTS:
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def check_address(address: str, allow_insecure: bool = False) -> str:
    """The scheduler address if it is safe to use (see the module doc), else a one-line error."""
    if not isinstance(address, str) or not address.strip():
        raise EggValueError("--scheduler is empty; give an address such as tls://scheduler.example:8786")
    address = address.strip()
    text = address if "://" in address else f"tcp://{address}"
    try:
        parts = urlsplit(text)
        host, _port = parts.hostname, parts.port  # .port checks that the port is a number
    except ValueError:
        raise EggValueError(f"--scheduler {address!r} is not an address; write e.g. tls://host:8786") from None
    scheme = parts.scheme.lower()
    if scheme == "inproc":
        return address
    if scheme not in ("tls", "tcp", "ws", "wss", "ucx") or not host:
        raise EggValueError(f"--scheduler {address!r} is not a Dask address; write e.g. tls://host:8786")
    if scheme in ("tls", "wss") or is_local(host) or allow_insecure:
        return address
    raise EggValueError(f"--scheduler {address!r} is unencrypted and not on this machine: {RISK}; use a tls:// "
                        "address, or --allow-insecure-scheduler on a network you trust")


NO_TLS = ("{address}: no TLS certificates are configured for Dask; set distributed.comm.tls (client "
          "certificate, key and CA) in the Dask configuration")


def tls_configured() -> bool:
    """Whether the Dask configuration names a client certificate and a CA (``distributed.comm.tls``):
    without them a ``tls://`` scheduler cannot be reached, so that is said before any connection."""
    import dask.config

    tls = dask.config.get("distributed.comm.tls", default={}) or {}
    return bool((tls.get("client") or {}).get("cert") and tls.get("ca-file"))


def connect(address: str, timeout: float = 10.0, allow_insecure: bool = False):
    """A ``distributed.Client`` on the scheduler at ``address`` (``timeout`` seconds to connect)."""
    address = check_address(address, allow_insecure)
    distributed = distributed_module()
    if address.startswith(("tls://", "wss://")) and not tls_configured():
        raise EggValueError(NO_TLS.format(address=address))
    try:
        return distributed.Client(address, timeout=f"{timeout}s")
    except EggError:
        raise
    except TypeError as exc:
        if "ssl" not in str(exc).lower():
            raise EggValueError(f"{address} does not answer as a Dask scheduler (TypeError); check the address "
                                "and port") from None
        raise EggValueError(NO_TLS.format(address=address)) from None
    except (OSError, TimeoutError):
        raise EggValueError(f"cannot reach the Dask scheduler at {address} within {timeout:g} s; check the "
                            "address and that the scheduler runs") from None
    except Exception as exc:  # noqa: BLE001 - whatever answered, it does not speak Dask's protocol
        raise EggValueError(f"{address} does not answer as a Dask scheduler ({type(exc).__name__}); check the "
                            "address and port") from None


def as_completed(futures):
    """``distributed.as_completed`` (imported on use)."""
    return distributed_module().as_completed(futures)
