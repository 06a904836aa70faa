"""Opening a native batch on either backend: in this process, or as a session on a server."""

from __future__ import annotations

from typing import Any

import numpy as np

from . import _native
from .errors import ConfigError


def open_batch(env_id: str, num_envs: int, *, config: Any, overrides: dict[str, Any] | None, seed: int,
               autoreset_mode: str, num_threads: int | None, backend: str, server: str | None,
               batch_size: int | None = None, timeout: float = 60.0) -> tuple[Any, Any]:
    """``(batch, local_server)``: a ``_native.Batch`` in-process, or a ``_native.ServerBatch``
    on the server ``server`` (on a private :class:`wheelgym.server.LocalServer` when None,
    returned so that the caller stops it at ``close()``)."""
    n = int(num_envs)
    if batch_size is not None and (isinstance(batch_size, bool) or not isinstance(batch_size, (int, np.integer))
                                   or not 1 <= int(batch_size) <= n):
        raise ConfigError(f"batch_size: expected an integer in [1, num_envs={n}], got {batch_size!r}")
    if backend == "inprocess":
        b = _native.Batch(env_id, int(num_envs), config=config, overrides=overrides, seed=int(seed),
                          autoreset_mode=autoreset_mode, num_threads=num_threads)
        return b, None
    if num_threads is not None:
        raise ConfigError("num_threads: with backend='server' the server's --threads decides")
    in_flight = 1 if batch_size is None else max(2, -(-n // int(batch_size)) + 1)
    local = None
    if server is None:
        from .server import LocalServer

        local = LocalServer()
        server = local.name
    try:
        b = _native.ServerBatch(env_id, n, server, config=config, overrides=overrides, seed=int(seed),
                                autoreset_mode=autoreset_mode, max_in_flight=min(in_flight, 256), timeout=float(timeout))
    except BaseException:
        if local is not None:
            local.stop()
        raise
    return b, local
