"""Connect to a Spot with the real SDK: ``create_standard_sdk`` → authenticate → time sync."""

from __future__ import annotations

import warnings
from typing import Any

from spotlight._checks import check_positive
from spotlight._deps import require
from spotlight.errors import InvalidInputError, RobotError
from spotlight.robot.spot._sdk import failure_of, sdk

__all__ = ["connect_spot"]


def connect_spot(
    hostname: str,
    *,
    username: str,
    password: str,
    port: int | None = None,
    cert: bytes | None = None,
    client_name: str = "spotlight",
    sync_timeout_s: float = 10.0,
) -> Any:
    """An authenticated, time-synced ``bosdyn.client.Robot`` (no lease, no power).

    Args:
        hostname: The robot's address (``"192.168.80.3"``, ``"127.0.0.1"`` for a loopback).
        username: Robot user name (read it from the environment, never from a file).
        password: Its password.
        port: gRPC TLS port when not the robot's 443.
        cert: PEM root certificate to trust instead of the SDK's Boston Dynamics one.
        client_name: Client name prefix the robot logs.
        sync_timeout_s: How long to wait for the first time sync (s).

    Returns:
        The SDK ``Robot``; pass it to :meth:`SpotClients.from_robot`.

    Raises:
        InvalidInputError: An empty hostname or a bad port.
        RobotError: Authentication or time sync failed (``failure`` from the SDK error).
    """
    if not isinstance(hostname, str) or not hostname:
        raise InvalidInputError("hostname: expected a robot address", argument="hostname")
    if port is not None and not (isinstance(port, int) and 0 < port < 65536):
        raise InvalidInputError(f"port: expected 1..65535, got {port!r}", argument="port")
    timeout = check_positive("sync_timeout_s", sync_timeout_s)
    errors = sdk().errors
    client = require("bosdyn.client", extra="spot")
    try:
        with warnings.catch_warnings():  # the SDK reads its root certificate with a deprecated
            warnings.simplefilter("ignore", DeprecationWarning)  # importlib.resources call
            bd_sdk = client.create_standard_sdk(client_name)
        if cert is not None:
            bd_sdk.cert = cert
        robot = bd_sdk.create_robot(hostname)
        if port is not None:
            robot.update_secure_channel_port(port)
        robot.authenticate(username, password)
        robot.time_sync.wait_for_sync(timeout_sec=timeout)
    except errors as exc:
        raise RobotError(f"connecting to {hostname}: {exc}", failure=failure_of(exc)) from exc
    return robot
