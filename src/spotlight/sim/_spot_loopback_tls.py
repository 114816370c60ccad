"""A throw-away TLS identity for the loopback Spot: a CA and a server certificate for ``*.spot.robot``.

The SDK's ``bosdyn.client.Robot`` always opens TLS channels and names each service by an
authority (``auth.spot.robot``, ``api.spot.robot`` …) through ``grpc.ssl_target_name_override``,
checked against the server certificate. A real robot's certificate is signed by Boston
Dynamics' CA (``bosdyn/client/resources/robot.pem``); the loopback's is signed by a CA made
here, and the client is told to trust it with the SDK's own switch,
``create_standard_sdk(..., cert_resource_glob=ca_path)``. The ``openssl`` command makes the
keys (no Python crypto package is needed).
"""

from __future__ import annotations

import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

from spotlight.errors import MissingDependencyError

__all__ = ["AUTHORITIES", "TlsFiles", "make_tls_files"]

AUTHORITIES = (
    "api.spot.robot",
    "auth.spot.robot",
    "id.spot.robot",
    "payload-registration.spot.robot",
)
"""The authorities the SDK asks for: its bootstrap ones and the directory's (``api``)."""


@dataclass(frozen=True, slots=True)
class TlsFiles:
    """PEM files of one loopback identity.

    Attributes:
        ca_cert: The CA certificate the client trusts (``cert_resource_glob``).
        server_cert: The server certificate (signed by the CA; SANs ``AUTHORITIES`` and
            ``*.spot.robot``).
        server_key: The server's private key.
    """

    ca_cert: Path
    server_cert: Path
    server_key: Path


def _openssl(args: list[str], cwd: Path) -> None:
    exe = shutil.which("openssl")
    if exe is None:
        raise MissingDependencyError(
            "the 'openssl' command is needed to make the loopback Spot's TLS certificate",
            module="openssl",
            extra="spot",
        )
    subprocess.run([exe, *args], cwd=cwd, check=True, capture_output=True, timeout=60)


def make_tls_files(folder: Path, *, days: int = 2) -> TlsFiles:
    """Make a CA and a server certificate for the spot.robot authorities in ``folder``.

    Args:
        folder: An existing, private directory (the key files are written there).
        days: Validity of both certificates.

    Returns:
        The three PEM paths.

    Raises:
        MissingDependencyError: Without the ``openssl`` command.
        subprocess.CalledProcessError: If openssl fails.
    """
    ec = ["-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes"]
    _openssl(
        [
            "req", "-x509", *ec, "-keyout", "ca.key", "-out", "ca.pem", "-days", str(days),
            "-subj", "/CN=spotlight loopback CA",
            "-addext", "basicConstraints=critical,CA:TRUE",
            "-addext", "keyUsage=critical,keyCertSign,cRLSign",
        ],
        folder,
    )  # fmt: skip
    _openssl(
        ["req", "-new", *ec, "-keyout", "server.key", "-out", "server.csr", "-subj",
         "/CN=api.spot.robot"],
        folder,
    )  # fmt: skip
    sans = ",".join(f"DNS:{a}" for a in (*AUTHORITIES, "*.spot.robot"))
    (folder / "server.ext").write_text(
        f"subjectAltName={sans}\nbasicConstraints=CA:FALSE\n"
        "keyUsage=critical,digitalSignature,keyEncipherment\nextendedKeyUsage=serverAuth\n",
        encoding="utf-8",
    )
    _openssl(
        ["x509", "-req", "-in", "server.csr", "-CA", "ca.pem", "-CAkey", "ca.key",
         "-CAcreateserial", "-out", "server.pem", "-days", str(days), "-extfile", "server.ext"],
        folder,
    )  # fmt: skip
    return TlsFiles(folder / "ca.pem", folder / "server.pem", folder / "server.key")
