"""A loopback Spot: the robot's gRPC services on 127.0.0.1, backed by the simulator.

:class:`SpotLoopback` serves what a Spot with an arm serves to the SDK — auth, directory, robot
id, time sync, lease, power, image, robot state and robot command, on the real ``bosdyn.api``
service definitions, over TLS — so that the unmodified ``bosdyn.client`` classes
(``create_standard_sdk``, ``Robot.authenticate``, ``Robot.time_sync``, ``LeaseClient``,
``ImageClient``, ``RobotStateClient``, ``RobotCommandClient``) and
:class:`~spotlight.robot.spot.SpotRobot` on top of them run against it as against a robot.

What it serves is shaped as a robot sends it: transforms snapshots rooted at ``body`` with
``vision``, ``odom``, ``gpe`` and ``flat_body``; the robot state with ``arm0.link_wr1`` and
``hand``; image snapshots chaining the camera sensors to ``arm0.link_wr1`` (no ``hand`` node);
a JPEG (or RAW) 640×480 ``hand_color_image``; a 224×171 time-of-flight ``hand_depth`` and
``hand_depth_in_hand_color_frame``, the depth registered to the colour camera (640×480,
sparse), both RAW ``PIXEL_FORMAT_DEPTH_U16`` with ``depth_scale`` 1000 units per metre; a robot
clock offset from the local one, learnt through time sync. Images are rendered by
:func:`~spotlight.sim.render` from a :class:`~spotlight.sim.SimulatedRobot` underneath (its
error model included) and commands move it: arm Cartesian and impedance trajectories, the claw,
named stow, SE(2) trajectories of the base, stops. Feedback changes with time: a command of
duration ``d`` runs ``d / time_scale`` wall seconds (``time_scale`` speeds tests up).

Example:
    >>> from spotlight import sim
    >>> with sim.SpotLoopback(sim.make_world("test_rig")) as spot:  # doctest: +SKIP
    ...     robot = spot.connect()  # an authenticated, time-synced bosdyn.client.Robot
"""

from __future__ import annotations

import logging
import shutil
import tempfile
from pathlib import Path
from types import TracebackType
from typing import Any

from spotlight._checks import check_positive
from spotlight._deps import require
from spotlight.errors import InvalidInputError
from spotlight.sim._models import World
from spotlight.sim._render import SensorModel
from spotlight.sim._robot import SimulatedRobot
from spotlight.sim._robot_config import SimulatedRobotConfig
from spotlight.sim._spot_loopback_arm import Contact
from spotlight.sim._spot_loopback_robot import LoopbackRobot
from spotlight.sim._spot_loopback_tls import TlsFiles, make_tls_files

__all__ = ["SpotLoopback"]

logger = logging.getLogger(__name__)

HOST = "127.0.0.1"


class SpotLoopback:
    """A Spot with an arm on ``127.0.0.1``, simulated (see the module docstring).

    Args:
        world: The simulated world (switch, lamp, door and drawer states change in it).
        config: The simulated robot's error model (``SimulatedRobotConfig()``: the figures
            of the simulator's own robot).
        seed: Seed of the error model and of the sensor noise.
        sensor: The hand cameras' sensor model (default ``SensorModel()``).
        time_scale: Commands run this many times faster than the wall clock (1: real time).
        clock_offset_s: The robot clock minus the local clock (s); time sync reports it.
        username: Login the auth service accepts.
        password: Its password.

    Raises:
        InvalidInputError: For a ``world`` that is not a :class:`World` or a bad number.
        MissingDependencyError: On :meth:`start` without ``bosdyn-client`` (extra ``spot``)
            or without the ``openssl`` command.
    """

    def __init__(
        self,
        world: World,
        *,
        config: SimulatedRobotConfig | None = None,
        seed: int = 0,
        sensor: SensorModel | None = None,
        time_scale: float = 20.0,
        clock_offset_s: float = 2.5,
        username: str = "user",
        password: str = "loopback",
    ) -> None:
        if not isinstance(world, World):
            raise InvalidInputError(
                f"world: expected a World, got {type(world).__name__}", argument="world"
            )
        self._robot = LoopbackRobot(
            world,
            config=config if config is not None else SimulatedRobotConfig(),
            seed=seed,
            sensor=sensor if sensor is not None else SensorModel(),
            time_scale=check_positive("time_scale", time_scale),
            clock_offset_s=float(clock_offset_s),
        )
        self.username, self.password = username, password
        self._server: Any = None
        self._folder: Path | None = None
        self._tls: TlsFiles | None = None
        self._port = 0
        self._sdk_robots: list[Any] = []

    # -- what a test may look at (truth: scoring only) -----------------------------------------
    @property
    def world(self) -> World:
        """The simulated world."""
        return self._robot.world

    @property
    def simulated_robot(self) -> SimulatedRobot:
        """The simulated robot underneath (its true and believed states)."""
        return self._robot.sim

    @property
    def contacts(self) -> list[Contact]:
        """Every press and turn the arm made, in order (true world frame; for scoring)."""
        with self._robot.lock:
            return list(self._robot.contacts)

    @property
    def hostname(self) -> str:
        """The address to give ``create_robot``."""
        return HOST

    @property
    def port(self) -> int:
        """The TLS port (``robot.update_secure_channel_port(port)``); 0 before :meth:`start`."""
        return self._port

    @property
    def ca_cert(self) -> Path:
        """The CA certificate to trust (``create_standard_sdk(..., cert_resource_glob=...)``).

        Raises:
            InvalidInputError: Before :meth:`start`.
        """
        if self._tls is None:
            raise InvalidInputError("ca_cert: start the loopback first", argument="ca_cert")
        return self._tls.ca_cert

    def estop(self) -> None:
        """Press the e-stop: motors off, running commands report ``STATUS_ROBOT_FROZEN``."""
        self._robot.estop()

    # -- lifecycle -----------------------------------------------------------------------------
    def start(self) -> SpotLoopback:
        """Make a TLS identity and serve on a free port of 127.0.0.1; returns ``self``."""
        if self._server is not None:
            return self
        grpc = require("grpc", extra="spot")
        require("bosdyn.client", extra="spot")
        from concurrent import futures

        from spotlight.sim._spot_loopback_services import (
            Credentials,
            add_services,
            token_interceptor,
        )

        self._folder = Path(tempfile.mkdtemp(prefix="spot-loopback-"))
        self._tls = make_tls_files(self._folder)
        creds = Credentials(self.username, self.password)
        server = grpc.server(
            futures.ThreadPoolExecutor(max_workers=8, thread_name_prefix="spot-loopback"),
            interceptors=[token_interceptor(creds)],
            options=[("grpc.max_send_message_length", 100 * 1024**2)],
        )
        add_services(server, self._robot, creds)
        key = self._tls.server_key.read_bytes()
        cert = self._tls.server_cert.read_bytes()
        self._port = server.add_secure_port(f"{HOST}:0", grpc.ssl_server_credentials([(key, cert)]))
        server.start()
        self._server = server
        logger.info("loopback Spot on %s:%d", HOST, self._port)
        return self

    def connect(self, client_name: str = "spotlight-loopback") -> Any:
        """An authenticated, time-synced ``bosdyn.client.Robot`` talking to this loopback.

        The same calls as for a robot (``create_standard_sdk``, ``create_robot``,
        ``authenticate``, ``time_sync.wait_for_sync``) with two differences a robot does not
        need: the CA to trust and the port. Lease and power are the caller's, as on a robot.
        """
        if self._server is None:
            self.start()
        bc = require("bosdyn.client", extra="spot")
        sdk = bc.create_standard_sdk(client_name, cert_resource_glob=str(self.ca_cert))
        robot = sdk.create_robot(HOST)
        robot.update_secure_channel_port(self._port)
        robot.authenticate(self.username, self.password)
        robot.time_sync.wait_for_sync()
        self._sdk_robots.append(robot)
        return robot

    def stop(self) -> None:
        """Stop serving, stop the SDK robots :meth:`connect` made, delete the TLS files."""
        for robot in self._sdk_robots:
            robot._shutdown()  # time-sync and token threads of the SDK robot
        self._sdk_robots.clear()
        if self._server is not None:
            self._server.stop(grace=None)
            self._server = None
        if self._folder is not None:
            shutil.rmtree(self._folder, ignore_errors=True)
            self._folder, self._tls = None, None

    def __enter__(self) -> SpotLoopback:
        return self.start()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.stop()
