"""The loopback Spot's gRPC services, on the real ``bosdyn.api`` service definitions.

Auth, directory, robot id, time sync, lease, power, image, robot state and robot command:
what ``create_standard_sdk(...).create_robot(host)``, ``robot.authenticate``,
``robot.time_sync``, ``LeaseClient``, ``robot.power_on``, ``ImageClient``,
``RobotStateClient`` and ``RobotCommandClient`` call. Every service but auth and robot id wants
the user token the auth service handed out (``authorization: Bearer …`` metadata).

Imports bosdyn and grpc at module level: import this module only where they are installed.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from typing import Any

from bosdyn.api import (
    auth_pb2,
    auth_service_pb2_grpc,
    directory_pb2,
    directory_service_pb2_grpc,
    header_pb2,
    image_pb2,
    image_service_pb2_grpc,
    lease_pb2,
    lease_service_pb2_grpc,
    power_pb2,
    power_service_pb2_grpc,
    robot_command_pb2,
    robot_command_service_pb2_grpc,
    robot_id_pb2,
    robot_id_service_pb2_grpc,
    robot_state_pb2,
    robot_state_service_pb2_grpc,
    time_sync_pb2,
    time_sync_service_pb2_grpc,
)

from spotlight._deps import require
from spotlight.sim._spot_loopback_commands import CommandRefusedError, parts_from_command
from spotlight.sim._spot_loopback_protos import (
    command_feedback,
    image_response,
    image_sources,
    robot_state,
    timestamp,
)
from spotlight.sim._spot_loopback_robot import LoopbackRobot

grpc: Any = require("grpc", extra="spot")
_Interceptor: Any = grpc.ServerInterceptor

__all__ = ["SERVICES", "Credentials", "add_services", "check_lease", "token_interceptor"]

SERVICES = (
    ("auth", "bosdyn.api.AuthService"),
    ("directory", "bosdyn.api.DirectoryService"),
    ("robot-id", "bosdyn.api.RobotIdService"),
    ("time-sync", "bosdyn.api.TimeSyncService"),
    ("lease", "bosdyn.api.LeaseService"),
    ("power", "bosdyn.api.PowerService"),
    ("image", "bosdyn.api.ImageService"),
    ("robot-state", "bosdyn.api.RobotStateService"),
    ("robot-command", "bosdyn.api.RobotCommandService"),
)
"""(name, type) of every service, as the directory lists them."""

_OPEN = ("/bosdyn.api.AuthService/", "/bosdyn.api.RobotIdService/")


@dataclass
class Credentials:
    """Who may log in, the token handed out, and the lease state (resource ``body``)."""

    username: str
    password: str
    token: str = "loopback-user-token"
    epoch: str = "loopback-epoch"
    sequence: int = 0
    owner: str = ""
    lock: threading.Lock = field(default_factory=threading.Lock)


def _header(request: Any, response: Any, robot: LoopbackRobot, received: float) -> Any:
    h = response.header
    h.request_header.CopyFrom(request.header)
    h.request_received_timestamp.CopyFrom(timestamp(received))
    h.response_timestamp.CopyFrom(timestamp(robot.robot_time()))
    h.error.code = header_pb2.CommonError.CODE_OK
    return response


class _Base:
    def __init__(self, robot: LoopbackRobot, creds: Credentials) -> None:
        self.robot, self.creds = robot, creds

    def _reply(self, request: Any, response: Any) -> Any:
        return _header(request, response, self.robot, self.robot.robot_time())


class _Auth(_Base, auth_service_pb2_grpc.AuthServiceServicer):  # type: ignore[misc]
    def GetAuthToken(self, request: Any, context: Any) -> Any:
        c = self.creds
        ok = (request.username == c.username and request.password == c.password) or (
            request.token == c.token
        )
        r = auth_pb2.GetAuthTokenResponse
        out = r(status=r.STATUS_OK, token=c.token) if ok else r(status=r.STATUS_INVALID_LOGIN)
        return self._reply(request, out)


class _Directory(_Base, directory_service_pb2_grpc.DirectoryServiceServicer):  # type: ignore[misc]
    def _entries(self) -> list[Any]:
        return [
            directory_pb2.ServiceEntry(name=n, type=t, authority="api.spot.robot")
            for n, t in SERVICES
        ]

    def ListServiceEntries(self, request: Any, context: Any) -> Any:
        out = directory_pb2.ListServiceEntriesResponse(service_entries=self._entries())
        return self._reply(request, out)

    def GetServiceEntry(self, request: Any, context: Any) -> Any:
        r = directory_pb2.GetServiceEntryResponse
        hits = [e for e in self._entries() if e.name == request.service_name]
        out = (
            r(status=r.STATUS_OK, service_entry=hits[0])
            if hits
            else r(status=r.STATUS_NONEXISTENT_SERVICE)
        )
        return self._reply(request, out)


class _RobotId(_Base, robot_id_service_pb2_grpc.RobotIdServiceServicer):  # type: ignore[misc]
    def GetRobotId(self, request: Any, context: Any) -> Any:
        rid = robot_id_pb2.RobotId(
            serial_number="loopback-0001", species="spot", version="5.2.0", nickname="loopback"
        )
        return self._reply(request, robot_id_pb2.RobotIdResponse(robot_id=rid))


class _TimeSync(_Base, time_sync_service_pb2_grpc.TimeSyncServiceServicer):  # type: ignore[misc]
    def TimeSyncUpdate(self, request: Any, context: Any) -> Any:
        received = self.robot.robot_time()
        out = time_sync_pb2.TimeSyncUpdateResponse(clock_identifier="loopback-clock")
        st = out.state
        st.status = time_sync_pb2.TimeSyncState.STATUS_OK
        st.best_estimate.clock_skew.FromNanoseconds(int(self.robot.clock_offset_s * 1e9))
        st.best_estimate.round_trip_time.FromNanoseconds(200_000)
        st.measurement_time.CopyFrom(timestamp(received))
        return _header(request, out, self.robot, received)


class _Lease(_Base, lease_service_pb2_grpc.LeaseServiceServicer):  # type: ignore[misc]
    def _lease(self) -> Any:
        c = self.creds
        return lease_pb2.Lease(resource="body", epoch=c.epoch, sequence=[c.sequence])

    def _grant(self, request: Any, cls: Any, take: bool) -> Any:
        c = self.creds
        with c.lock:
            client = request.header.client_name
            if c.owner and c.owner != client and not take:
                return self._reply(request, cls(status=cls.STATUS_RESOURCE_ALREADY_CLAIMED))
            c.sequence += 1
            c.owner = client
            owner = lease_pb2.LeaseOwner(client_name=client)
            return self._reply(
                request, cls(status=cls.STATUS_OK, lease=self._lease(), lease_owner=owner)
            )

    def AcquireLease(self, request: Any, context: Any) -> Any:
        return self._grant(request, lease_pb2.AcquireLeaseResponse, take=False)

    def TakeLease(self, request: Any, context: Any) -> Any:
        return self._grant(request, lease_pb2.TakeLeaseResponse, take=True)

    def ReturnLease(self, request: Any, context: Any) -> Any:
        with self.creds.lock:
            self.creds.owner = ""
        r = lease_pb2.ReturnLeaseResponse
        return self._reply(request, r(status=r.STATUS_OK))

    def RetainLease(self, request: Any, context: Any) -> Any:
        out = lease_pb2.RetainLeaseResponse(lease_use_result=check_lease(self.creds, request.lease))
        return self._reply(request, out)

    def ListLeases(self, request: Any, context: Any) -> Any:
        res = lease_pb2.LeaseResource(resource="body", lease=self._lease())
        return self._reply(request, lease_pb2.ListLeasesResponse(resources=[res]))


def check_lease(creds: Credentials, lease: Any) -> Any:
    """The ``LeaseUseResult`` of a request's lease against the current one."""
    r = lease_pb2.LeaseUseResult
    out = r(attempted_lease=lease)
    with creds.lock:
        if not creds.owner or not lease.sequence or lease.resource != "body":
            out.status = r.STATUS_INVALID_LEASE if creds.owner else r.STATUS_UNMANAGED
        elif lease.epoch != creds.epoch:
            out.status = r.STATUS_WRONG_EPOCH
        elif lease.sequence[0] < creds.sequence:
            out.status = r.STATUS_OLDER
        elif lease.sequence[0] > creds.sequence:
            out.status = r.STATUS_INVALID_LEASE
        else:
            out.status = r.STATUS_OK
        out.latest_known_lease.CopyFrom(
            lease_pb2.Lease(resource="body", epoch=creds.epoch, sequence=[creds.sequence])
        )
    return out


class _Power(_Base, power_service_pb2_grpc.PowerServiceServicer):  # type: ignore[misc]
    def PowerCommand(self, request: Any, context: Any) -> Any:
        use = check_lease(self.creds, request.lease)
        out = power_pb2.PowerCommandResponse(lease_use_result=use, power_command_id=1)
        robot = self.robot
        with robot.lock:
            if use.status != use.STATUS_OK:
                out.status = power_pb2.STATUS_UNKNOWN
            elif robot.estopped and request.request == power_pb2.PowerCommandRequest.REQUEST_ON:
                out.status = power_pb2.STATUS_ESTOPPED
            else:
                robot.powered = request.request == power_pb2.PowerCommandRequest.REQUEST_ON
                out.status = power_pb2.STATUS_SUCCESS
        return self._reply(request, out)

    def PowerCommandFeedback(self, request: Any, context: Any) -> Any:
        out = power_pb2.PowerCommandFeedbackResponse(status=power_pb2.STATUS_SUCCESS)
        return self._reply(request, out)


class _Image(_Base, image_service_pb2_grpc.ImageServiceServicer):  # type: ignore[misc]
    def ListImageSources(self, request: Any, context: Any) -> Any:
        sources = image_sources(self.robot.sim.intrinsics)
        out = image_pb2.ListImageSourcesResponse(image_sources=list(sources.values()))
        return self._reply(request, out)

    def GetImage(self, request: Any, context: Any) -> Any:
        robot = self.robot
        with robot.lock:
            robot.advance()
            sources = image_sources(robot.sim.intrinsics)
            shot, T_vision_color = robot.capture()
            acquired = robot.robot_time()
            responses = [
                image_response(robot, req, sources, shot, T_vision_color, acquired)
                for req in request.image_requests
            ]
        return self._reply(request, image_pb2.GetImageResponse(image_responses=responses))


class _State(_Base, robot_state_service_pb2_grpc.RobotStateServiceServicer):  # type: ignore[misc]
    def GetRobotState(self, request: Any, context: Any) -> Any:
        with self.robot.lock:
            self.robot.advance()
            state = robot_state(self.robot)
        return self._reply(request, robot_state_pb2.RobotStateResponse(robot_state=state))


class _Command(_Base, robot_command_service_pb2_grpc.RobotCommandServiceServicer):  # type: ignore[misc]
    def RobotCommand(self, request: Any, context: Any) -> Any:
        r = robot_command_pb2.RobotCommandResponse
        use = check_lease(self.creds, request.lease)
        out = r(lease_use_result=use)
        robot = self.robot
        with robot.lock:
            if use.status != use.STATUS_OK:
                out.status = r.STATUS_UNKNOWN
            elif not robot.powered:
                out.status = r.STATUS_NOT_POWERED_ON
            else:
                try:
                    end_time = _end_time(request.command)
                    parts = parts_from_command(robot, request.command, end_time)
                except CommandRefusedError as exc:
                    out.status, out.message = r.Status.Value(exc.status), str(exc)
                else:
                    out.robot_command_id = robot.accept(parts)
                    out.status = r.STATUS_OK
        return self._reply(request, out)

    def RobotCommandFeedback(self, request: Any, context: Any) -> Any:
        out = robot_command_pb2.RobotCommandFeedbackResponse()
        robot = self.robot
        with robot.lock:
            robot.advance()
            if request.robot_command_id in robot.commands:
                out.feedback.CopyFrom(command_feedback(robot, request.robot_command_id))
            else:
                _header(request, out, robot, robot.robot_time())
                out.header.error.code = header_pb2.CommonError.CODE_INVALID_REQUEST
                out.header.error.message = f"unknown command id {request.robot_command_id}"
                return out
        return self._reply(request, out)


def _end_time(command: Any) -> float | None:
    """Robot-clock end time of a mobility command (the SDK applies it only there), or None."""
    sc = command.synchronized_command
    if not sc.HasField("mobility_command"):
        return None
    m = sc.mobility_command
    which = m.WhichOneof("command")
    if which == "se2_trajectory_request":
        t = m.se2_trajectory_request.end_time
        return t.seconds + t.nanos * 1e-9 if m.se2_trajectory_request.HasField("end_time") else None
    return None


class _TokenCheck(_Interceptor):  # type: ignore[misc]
    """Refuses calls without the user token (except to auth and robot id)."""

    def __init__(self, creds: Credentials) -> None:
        self.creds = creds

    def intercept_service(self, continuation: Any, details: Any) -> Any:
        if details.method.startswith(_OPEN):
            return continuation(details)
        meta = dict(details.invocation_metadata or ())
        if meta.get("authorization") == f"Bearer {self.creds.token}":
            return continuation(details)

        def deny(request: Any, context: Any) -> Any:
            context.abort(grpc.StatusCode.UNAUTHENTICATED, "401 Unauthorized: no valid user token")

        return grpc.unary_unary_rpc_method_handler(deny)


def add_services(server: Any, robot: LoopbackRobot, creds: Credentials) -> None:
    """Register every loopback service on a ``grpc.Server``."""
    m = {
        auth_service_pb2_grpc.add_AuthServiceServicer_to_server: _Auth,
        directory_service_pb2_grpc.add_DirectoryServiceServicer_to_server: _Directory,
        robot_id_service_pb2_grpc.add_RobotIdServiceServicer_to_server: _RobotId,
        time_sync_service_pb2_grpc.add_TimeSyncServiceServicer_to_server: _TimeSync,
        lease_service_pb2_grpc.add_LeaseServiceServicer_to_server: _Lease,
        power_service_pb2_grpc.add_PowerServiceServicer_to_server: _Power,
        image_service_pb2_grpc.add_ImageServiceServicer_to_server: _Image,
        robot_state_service_pb2_grpc.add_RobotStateServiceServicer_to_server: _State,
        robot_command_service_pb2_grpc.add_RobotCommandServiceServicer_to_server: _Command,
    }
    for add, cls in m.items():
        add(cls(robot, creds), server)


def token_interceptor(creds: Credentials) -> Any:
    """The interceptor that checks user tokens."""
    return _TokenCheck(creds)
