"""The VLM clients' limits against hostile local servers (raw sockets on 127.0.0.1, port 0).

* one deadline per attempt: a server that trickles its headers byte by byte, trickles its body,
  or accepts and never answers costs at most ``timeout_s × (max_retries + 1) + backoff``, for the
  sync and the async client alike (the bounds asserted here are generous so that they cannot
  flake on a loaded machine; the measured figures are in ``benchmarks/reliability_vlm.py``);
* the response body (declared or streamed) and the answer length are capped by
  ``VLMClientConfig.max_response_bytes`` / ``max_answer_chars`` and refused with a typed error.
"""

from __future__ import annotations

import asyncio
import gzip
import json
import socket
import threading
import time
import tracemalloc
import zlib
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
import pytest

from spotlight.affordance import AsyncOpenAICompatibleClient, OpenAICompatibleClient
from spotlight.affordance import VLMClientConfig as Config
from spotlight.affordance._parse import MAX_ANSWER_CHARS
from spotlight.errors import VLMResponseError, VLMTimeoutError

Handler = Callable[[socket.socket, threading.Event], None]

#: How long a hostile handler keeps going at most (an unbounded client would take this long).
HOSTILE_FOR_S = 20.0
TIMEOUT_S = 0.5
RETRIES = 1
BACKOFF_S = 0.02
#: Generous slack for scheduling on a loaded 2-core machine; far below HOSTILE_FOR_S.
SLACK_S = 4.0


class RawServer:
    """A TCP server on 127.0.0.1 that runs ``handler(conn, stop)`` for each connection."""

    def __init__(self, handler: Handler) -> None:
        self.handler = handler
        self.stop = threading.Event()
        self.sock = socket.create_server(("127.0.0.1", 0))
        self.sock.settimeout(0.05)
        self.url = f"http://127.0.0.1:{self.sock.getsockname()[1]}/v1"
        self.connections = 0
        self.closed_at: list[float] = []  # when the client hung up, per connection
        self._conns: list[socket.socket] = []
        self._thread = threading.Thread(target=self._serve, daemon=True)
        self._thread.start()

    def _serve(self) -> None:
        while not self.stop.is_set():
            try:
                conn, _ = self.sock.accept()
            except (TimeoutError, OSError):
                continue
            self.connections += 1
            self._conns.append(conn)
            threading.Thread(target=self._run, args=(conn,), daemon=True).start()

    def _run(self, conn: socket.socket) -> None:
        try:
            self.handler(conn, self.stop)
        except OSError:  # the client hung up
            self.closed_at.append(time.monotonic())
        finally:
            conn.close()

    def close(self) -> None:
        self.stop.set()
        self._thread.join(timeout=5)
        self.sock.close()
        for conn in self._conns:
            conn.close()


@pytest.fixture
def serve() -> Iterator[Callable[[Handler], RawServer]]:
    servers: list[RawServer] = []

    def start(handler: Handler) -> RawServer:
        servers.append(RawServer(handler))
        return servers[-1]

    yield start
    for s in servers:
        s.close()


def read_request(conn: socket.socket) -> None:
    """Read one request (headers and a Content-Length body)."""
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


def trickle(conn: socket.socket, stop: threading.Event, data: bytes, every_s: float) -> None:
    """Send ``data`` one byte every ``every_s`` seconds (for at most HOSTILE_FOR_S)."""
    end = time.monotonic() + HOSTILE_FOR_S
    for i in range(len(data)):
        if stop.is_set() or time.monotonic() > end:
            return
        conn.sendall(data[i : i + 1])
        time.sleep(every_s)


def trickle_headers(conn: socket.socket, stop: threading.Event) -> None:
    read_request(conn)
    conn.sendall(b"HTTP/1.1 200 OK\r\n")
    trickle(conn, stop, b"X-Pad: " + b"a" * 50_000 + b"\r\n", 0.02)


def trickle_body(conn: socket.socket, stop: threading.Event) -> None:
    read_request(conn)
    conn.sendall(
        b"HTTP/1.1 200 OK\r\nContent-Type: application/json\r\nContent-Length: 50000\r\n\r\n"
    )
    trickle(conn, stop, b" " * 50_000, 0.02)


def never_answer(conn: socket.socket, stop: threading.Event) -> None:
    read_request(conn)
    conn.settimeout(0.05)
    end = time.monotonic() + HOSTILE_FOR_S
    while not stop.is_set() and time.monotonic() < end:
        try:
            if conn.recv(1) == b"":
                raise ConnectionResetError  # the client hung up
        except TimeoutError:
            continue


HOSTILE = {"trickle_headers": trickle_headers, "trickle_body": trickle_body, "silent": never_answer}


def config(**kw: Any) -> Config:
    settings: dict[str, Any] = {
        "timeout_s": TIMEOUT_S,
        "connect_timeout_s": TIMEOUT_S,
        "max_retries": RETRIES,
        "backoff_initial_s": BACKOFF_S,
        "backoff_max_s": BACKOFF_S,
    }
    settings.update(kw)
    return Config(**settings)


def bound_s() -> float:
    """``timeout_s × (max_retries + 1) + backoff`` for :func:`config`."""
    return TIMEOUT_S * (RETRIES + 1) + BACKOFF_S * RETRIES


@pytest.fixture
def image() -> np.ndarray:
    return np.random.default_rng(0).integers(0, 256, (24, 24, 3), dtype=np.uint8)


def vlm_threads() -> list[threading.Thread]:
    return [t for t in threading.enumerate() if t.name == "vlm-attempt"]


@pytest.mark.parametrize("mode", sorted(HOSTILE))
def test_sync_deadline_holds(
    serve: Callable[[Handler], RawServer], image: np.ndarray, mode: str
) -> None:
    server = serve(HOSTILE[mode])
    before = set(vlm_threads())
    with OpenAICompatibleClient(base_url=server.url, model="m", api_key="k", config=config()) as c:
        t0 = time.monotonic()
        with pytest.raises(VLMTimeoutError):
            c.complete("x", [image])
        elapsed = time.monotonic() - t0
    assert elapsed <= bound_s() + SLACK_S, f"{mode}: {elapsed:.2f} s"
    assert elapsed >= TIMEOUT_S * (RETRIES + 1) * 0.9  # it did wait for each attempt
    assert server.connections == RETRIES + 1
    # the abandoned attempts' sockets were shut down, so their worker threads end too
    end = time.monotonic() + SLACK_S
    while set(vlm_threads()) - before and time.monotonic() < end:
        time.sleep(0.02)
    assert not set(vlm_threads()) - before


@pytest.mark.parametrize("mode", sorted(HOSTILE))
def test_async_deadline_holds(
    serve: Callable[[Handler], RawServer], image: np.ndarray, mode: str
) -> None:
    server = serve(HOSTILE[mode])

    async def main() -> float:
        async with AsyncOpenAICompatibleClient(
            base_url=server.url, model="m", api_key="k", config=config()
        ) as c:
            t0 = time.monotonic()
            with pytest.raises(VLMTimeoutError):
                await c.complete("x", [image])
            return time.monotonic() - t0

    elapsed = asyncio.run(main())
    assert elapsed <= bound_s() + SLACK_S, f"{mode}: {elapsed:.2f} s"
    assert server.connections == RETRIES + 1


def test_trickled_headers_on_a_reused_connection(
    serve: Callable[[Handler], RawServer], image: np.ndarray
) -> None:
    """A keep-alive connection that answered once, then trickles: the caller is still bounded."""
    ok = _completion_bytes("fine")

    def handler(conn: socket.socket, stop: threading.Event) -> None:
        read_request(conn)
        conn.sendall(ok)
        read_request(conn)
        conn.sendall(b"HTTP/1.1 200 OK\r\n")
        trickle(conn, stop, b"X-Pad: " + b"a" * 50_000 + b"\r\n", 0.02)

    server = serve(handler)
    with OpenAICompatibleClient(
        base_url=server.url, model="m", api_key="k", config=config(max_retries=0)
    ) as c:
        assert c.complete("x", [image]) == "fine"
        t0 = time.monotonic()
        with pytest.raises(VLMTimeoutError):
            c.complete("x", [image])
        elapsed = time.monotonic() - t0
    assert elapsed <= TIMEOUT_S + SLACK_S
    assert server.connections == 1


def _completion_bytes(content: str, *, extra_headers: bytes = b"") -> bytes:
    body = json.dumps(
        {"choices": [{"index": 0, "message": {"role": "assistant", "content": content}}]}
    ).encode()
    return (
        b"HTTP/1.1 200 OK\r\nContent-Type: application/json\r\n"
        + extra_headers
        + f"Content-Length: {len(body)}\r\n\r\n".encode()
        + body
    )


def _reply(data: bytes) -> Handler:
    def handler(conn: socket.socket, stop: threading.Event) -> None:
        read_request(conn)
        conn.sendall(data)
        stop.wait(2.0)

    return handler


def _chunked_forever(conn: socket.socket, stop: threading.Event) -> None:
    read_request(conn)
    conn.sendall(
        b"HTTP/1.1 200 OK\r\nContent-Type: application/json\r\nTransfer-Encoding: chunked\r\n\r\n"
    )
    chunk = b"a" * 65536
    frame = f"{len(chunk):x}\r\n".encode() + chunk + b"\r\n"
    end = time.monotonic() + HOSTILE_FOR_S
    while not stop.is_set() and time.monotonic() < end:
        conn.sendall(frame)


def _both(url: str, cfg: Config, image: np.ndarray) -> list[BaseException]:
    """Run one request on the sync and one on the async client; return what each raised."""
    errors: list[BaseException] = []
    with OpenAICompatibleClient(base_url=url, model="m", api_key="k", config=cfg) as c:
        try:
            c.complete("x", [image])
        except Exception as exc:  # noqa: BLE001
            errors.append(exc)

    async def main() -> None:
        async with AsyncOpenAICompatibleClient(
            base_url=url, model="m", api_key="k", config=cfg
        ) as ac:
            try:
                await ac.complete("x", [image])
            except Exception as exc:  # noqa: BLE001
                errors.append(exc)

    asyncio.run(main())
    return errors


def test_declared_body_over_the_cap_refused_unread(
    serve: Callable[[Handler], RawServer], image: np.ndarray
) -> None:
    head = b"HTTP/1.1 200 OK\r\nContent-Type: application/json\r\nContent-Length: 999999999\r\n\r\n"
    server = serve(_reply(head + b"{"))
    errors = _both(server.url, config(max_retries=0, max_response_bytes=4096), image)
    assert len(errors) == 2
    for err in errors:
        assert isinstance(err, VLMResponseError)
        assert "max_response_bytes=4096" in str(err)
        assert err.status_code == 200


def test_streamed_body_over_the_cap_refused(
    serve: Callable[[Handler], RawServer], image: np.ndarray
) -> None:
    server = serve(_chunked_forever)
    t0 = time.monotonic()
    errors = _both(server.url, config(max_retries=0, timeout_s=30.0), image)
    assert time.monotonic() - t0 < 30.0  # refused at the cap, not at the deadline
    assert len(errors) == 2
    for err in errors:
        assert isinstance(err, VLMResponseError)
        assert "max_response_bytes" in str(err)


def test_answer_longer_than_max_answer_chars_refused(
    serve: Callable[[Handler], RawServer], image: np.ndarray
) -> None:
    server = serve(_reply(_completion_bytes("x" * 5000)))
    errors = _both(server.url, config(max_retries=0, max_answer_chars=4096), image)
    assert len(errors) == 2
    for err in errors:
        assert isinstance(err, VLMResponseError)
        assert "max_answer_chars=4096" in str(err)
        assert err.raw is not None
        assert len(err.raw) < 1000  # an excerpt, not the whole answer


def test_answer_at_the_limit_passes(
    serve: Callable[[Handler], RawServer], image: np.ndarray
) -> None:
    server = serve(_reply(_completion_bytes("y" * 4096)))
    cfg = config(max_retries=0, max_answer_chars=4096)
    with OpenAICompatibleClient(base_url=server.url, model="m", api_key="k", config=cfg) as c:
        assert c.complete("x", [image]) == "y" * 4096


def test_limits_are_documented_config_fields() -> None:
    cfg = Config()
    assert cfg.max_response_bytes == 4 * 1024 * 1024
    assert cfg.max_answer_chars == MAX_ANSWER_CHARS  # the parsers accept no longer answer
    for name in ("max_response_bytes", "max_answer_chars", "timeout_s"):
        assert Config.model_fields[name].description


def _encoded_reply(body: bytes, encoding: str) -> bytes:
    return (
        b"HTTP/1.1 200 OK\r\nContent-Type: application/json\r\n"
        + f"Content-Encoding: {encoding}\r\nContent-Length: {len(body)}\r\n\r\n".encode()
        + body
    )


def _completion_json(content: str) -> bytes:
    return json.dumps(
        {"choices": [{"index": 0, "message": {"role": "assistant", "content": content}}]}
    ).encode()


@pytest.mark.parametrize(
    ("encoding", "pack"),
    [
        ("gzip", gzip.compress),
        ("deflate", zlib.compress),
        ("deflate", lambda b: zlib.compress(b)[2:-4]),  # raw deflate, as some servers send it
    ],
    ids=["gzip", "zlib-deflate", "raw-deflate"],
)
def test_compressed_answers_are_inflated(
    serve: Callable[[Handler], RawServer],
    image: np.ndarray,
    encoding: str,
    pack: Callable[[bytes], bytes],
) -> None:
    server = serve(_reply(_encoded_reply(pack(_completion_json("squeezed")), encoding)))
    assert _answers(server.url, config(max_retries=0), image) == ["squeezed", "squeezed"]


def test_compression_bomb_refused_at_the_cap(
    serve: Callable[[Handler], RawServer], image: np.ndarray
) -> None:
    bomb = gzip.compress(b" " * (64 * 1024 * 1024), compresslevel=9)  # 64 MiB in ~64 KB
    assert len(bomb) < 200_000
    server = serve(_reply(_encoded_reply(bomb, "gzip")))
    tracemalloc.start()
    try:
        errors = _both(server.url, config(max_retries=0, max_response_bytes=1 << 20), image)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 16 * 1024 * 1024  # never inflated past the 1 MiB cap (plus small change)
    assert len(errors) == 2
    for err in errors:
        assert isinstance(err, VLMResponseError)
        assert "max_response_bytes" in str(err)


@pytest.mark.parametrize("encoding", ["br", "zstd", "gzip, br", "compress"])
def test_other_encodings_refused(
    serve: Callable[[Handler], RawServer], image: np.ndarray, encoding: str
) -> None:
    server = serve(_reply(_encoded_reply(b"\x00" * 64, encoding)))
    errors = _both(server.url, config(max_retries=0), image)
    assert len(errors) == 2
    for err in errors:
        assert isinstance(err, VLMResponseError)
        assert "content-encoding" in str(err)


def _answers(url: str, cfg: Config, image: np.ndarray) -> list[str]:
    with OpenAICompatibleClient(base_url=url, model="m", api_key="k", config=cfg) as c:
        first = c.complete("x", [image])

    async def main() -> str:
        async with AsyncOpenAICompatibleClient(
            base_url=url, model="m", api_key="k", config=cfg
        ) as ac:
            return await ac.complete("x", [image])

    return [first, asyncio.run(main())]
