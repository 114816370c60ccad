"""VLM client limits against hostile loopback servers: wall time per failed request.

Run: ``python benchmarks/reliability_vlm.py [--quick]``. Writes
``benchmarks/results/reliability_vlm.json``.

Three hostile servers on 127.0.0.1 (raw sockets, each bounded to 60 s of hostility):

* ``trickle_headers``: answers ``HTTP/1.1 200 OK`` and then one header byte every 20 ms;
* ``trickle_body``: full headers (``Content-Length: 50000``) and then one body byte every 20 ms;
* ``silent``: accepts and reads the request, never answers.

For each, the sync :class:`OpenAICompatibleClient` and the async twin make one request with
``timeout_s`` T and ``max_retries`` R (real backoff sleeps). The promise (issue 27): the request
fails with ``VLMTimeoutError`` within ``T × (R + 1) + backoff``, where ``backoff`` is the time
actually slept between attempts. The table shows the wall time, that bound, the excess over it and
whether the sync attempts' worker threads were gone 1 s later (their sockets shut down).
Before the per-attempt deadline, the sync client took 136 s against ``trickle_headers`` with
``timeout_s=2`` (the figure in issue 27); here it is bounded by the hostile window only.
"""

from __future__ import annotations

import argparse
import asyncio
import socket
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import print_table, write_result

from spotlight.affordance import (
    AsyncOpenAICompatibleClient,
    OpenAICompatibleClient,
    VLMClientConfig,
)
from spotlight.affordance._images import encode_image
from spotlight.errors import SpotlightError

HOSTILE_FOR_S = 60.0


def _read_request(conn: socket.socket) -> None:
    conn.settimeout(5.0)
    data = b""
    while b"\r\n\r\n" not in data:
        chunk = conn.recv(65536)
        if not chunk:
            raise ConnectionResetError
        data += chunk
    head, rest = data.split(b"\r\n\r\n", 1)
    length = 0
    for line in head.split(b"\r\n")[1:]:
        name, _, value = line.partition(b":")
        if name.strip().lower() == b"content-length":
            length = int(value)
    while len(rest) < length:
        chunk = conn.recv(65536)
        if not chunk:
            raise ConnectionResetError
        rest += chunk


def _trickle(conn: socket.socket, stop: threading.Event, data: bytes) -> None:
    end = time.monotonic() + HOSTILE_FOR_S
    for i in range(len(data)):
        if stop.is_set() or time.monotonic() > end:
            return
        conn.sendall(data[i : i + 1])
        time.sleep(0.02)


def trickle_headers(conn: socket.socket, stop: threading.Event) -> None:
    """``200 OK`` and then one header byte every 20 ms."""
    _read_request(conn)
    conn.sendall(b"HTTP/1.1 200 OK\r\n")
    _trickle(conn, stop, b"X-Pad: " + b"a" * 100_000 + b"\r\n")


def trickle_body(conn: socket.socket, stop: threading.Event) -> None:
    """Full headers and then one body byte every 20 ms."""
    _read_request(conn)
    conn.sendall(
        b"HTTP/1.1 200 OK\r\nContent-Type: application/json\r\nContent-Length: 50000\r\n\r\n"
    )
    _trickle(conn, stop, b" " * 50_000)


def silent(conn: socket.socket, stop: threading.Event) -> None:
    """Read the request, never answer (until the client hangs up)."""
    _read_request(conn)
    conn.settimeout(0.05)
    end = time.monotonic() + HOSTILE_FOR_S
    while not stop.is_set() and time.monotonic() < end:
        try:
            if conn.recv(1) == b"":
                return
        except TimeoutError:
            continue


HOSTILE: dict[str, Callable[[socket.socket, threading.Event], None]] = {
    "trickle_headers": trickle_headers,
    "trickle_body": trickle_body,
    "silent": silent,
}


class _Server:
    def __init__(self, handler: Callable[[socket.socket, threading.Event], None]) -> None:
        self.handler = handler
        self.stop = threading.Event()
        self.sock = socket.create_server(("127.0.0.1", 0))
        self.sock.settimeout(0.05)
        self.url = f"http://127.0.0.1:{self.sock.getsockname()[1]}/v1"
        self.connections = 0
        self._conns: list[socket.socket] = []
        self._thread = threading.Thread(target=self._serve, daemon=True)
        self._thread.start()

    def _serve(self) -> None:
        while not self.stop.is_set():
            try:
                conn, _ = self.sock.accept()
            except OSError:
                continue
            self.connections += 1
            self._conns.append(conn)
            threading.Thread(target=self._run, args=(conn,), daemon=True).start()

    def _run(self, conn: socket.socket) -> None:
        try:
            self.handler(conn, self.stop)
        except OSError:
            pass
        finally:
            conn.close()

    def close(self) -> None:
        self.stop.set()
        self._thread.join(timeout=5)
        self.sock.close()
        for conn in self._conns:
            conn.close()


def _workers() -> int:
    return sum(t.name == "vlm-attempt" for t in threading.enumerate())


def measure(mode: str, flavour: str, cfg: VLMClientConfig) -> dict[str, Any]:
    """One failed request against the ``mode`` server; wall time, bound and outcome."""
    server = _Server(HOSTILE[mode])
    image = np.zeros((32, 32, 3), np.uint8)
    slept: list[float] = []
    outcome = "answered"
    t0 = [0.0]  # set once the client is built: the wall time is that of complete()
    try:
        if flavour == "sync":

            def sleep(s: float) -> None:
                slept.append(s)
                time.sleep(s)

            with OpenAICompatibleClient(
                base_url=server.url, model="m", api_key="k", config=cfg, sleep=sleep
            ) as c:
                t0[0] = time.monotonic()
                c.complete("x", [image])
        else:

            async def asleep(s: float) -> None:
                slept.append(s)
                await asyncio.sleep(s)

            async def main() -> None:
                async with AsyncOpenAICompatibleClient(
                    base_url=server.url, model="m", api_key="k", config=cfg, sleep=asleep
                ) as c:
                    t0[0] = time.monotonic()
                    await c.complete("x", [image])

            asyncio.run(main())
    except SpotlightError as exc:
        outcome = type(exc).__name__
    wall = time.monotonic() - t0[0]
    time.sleep(1.0)
    left = _workers()
    server.close()
    bound = cfg.timeout_s * (cfg.max_retries + 1) + sum(slept)
    return {
        "server": mode,
        "client": flavour,
        "error": outcome,
        "attempts": server.connections,
        "wall_s": round(wall, 3),
        "bound_s": round(bound, 3),
        "excess_s": round(wall - bound, 3),
        "within": wall <= bound + 0.25,
        "workers_left_1s": left,
    }


def main(argv: list[str] | None = None) -> int:
    """Run every hostile server against both clients, print the table and write the JSON."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="timeout_s 0.5, max_retries 1")
    args = ap.parse_args(argv)
    timeout_s, retries = (0.5, 1) if args.quick else (2.0, 2)
    cfg = VLMClientConfig(timeout_s=timeout_s, connect_timeout_s=timeout_s, max_retries=retries)
    encode_image(np.zeros((32, 32, 3), np.uint8), image_format="png")  # first-call warm-up
    rows = [measure(mode, flavour, cfg) for mode in HOSTILE for flavour in ("sync", "async")]
    print_table(
        rows,
        title=f"VLM client vs hostile servers (timeout_s={timeout_s:g}, max_retries={retries}, "
        "real backoff; bound = timeout_s × (max_retries + 1) + backoff slept)",
    )
    path = write_result(
        "reliability_vlm",
        {
            "timeout_s": timeout_s,
            "max_retries": retries,
            "backoff_initial_s": cfg.backoff_initial_s,
            "hostile_for_s": HOSTILE_FOR_S,
            "before_fix_sync_trickle_headers_s": 136.0,
            "rows": rows,
            "all_within_bound": all(r["within"] for r in rows),
        },
    )
    print(f"\nwrote {path}")
    return 0 if all(r["within"] and r["error"] == "VLMTimeoutError" for r in rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
