"""A WebSocket relay on 127.0.0.1 that lets Foxglove Studio 1.48 reach the live server.

Studio 1.48 offers only the subprotocol ``foxglove.websocket.v1``; foxglove-sdk 0.30 (the
live server) accepts only ``foxglove.sdk.v1`` and refuses the handshake otherwise (HTTP
400; Studio shows "Connection failed"). The two name the same wire protocol (the SDK's
change of name, see docs/viewer.md), so this relay accepts the old name from the browser,
connects upstream with the new one, and copies every frame both ways unchanged.
"""

from __future__ import annotations

import asyncio
import threading
from typing import Any

OLD, NEW = "foxglove.websocket.v1", "foxglove.sdk.v1"


class SubprotocolRelay:
    """Listen on 127.0.0.1 (free port); relay each client to ``upstream_url``."""

    def __init__(self, upstream_url: str) -> None:
        self.upstream_url = upstream_url
        self.port = 0
        self.clients = 0
        self._loop = asyncio.new_event_loop()
        self._ready = threading.Event()
        self._stop: asyncio.Event | None = None
        self._thread = threading.Thread(target=self._run, name="ws-relay", daemon=True)
        self._thread.start()
        if not self._ready.wait(10):
            raise RuntimeError("relay did not start")

    def _run(self) -> None:
        asyncio.set_event_loop(self._loop)
        self._loop.run_until_complete(self._serve())

    async def _serve(self) -> None:
        from websockets.asyncio.server import serve

        self._stop = asyncio.Event()
        async with serve(self._relay, "127.0.0.1", 0, subprotocols=[OLD], max_size=None) as server:  # type: ignore[list-item]
            self.port = int(next(iter(server.sockets)).getsockname()[1])
            self._ready.set()
            await self._stop.wait()

    async def _relay(self, client: Any) -> None:
        from websockets.asyncio.client import connect

        self.clients += 1
        async with connect(self.upstream_url, subprotocols=[NEW], max_size=None, open_timeout=10) as upstream:  # type: ignore[list-item]

            async def pipe(src: Any, dst: Any) -> None:
                from websockets.exceptions import ConnectionClosed

                try:
                    async for frame in src:
                        await dst.send(frame)
                except ConnectionClosed:
                    pass

            tasks = [asyncio.create_task(pipe(client, upstream)), asyncio.create_task(pipe(upstream, client))]
            _, pending = await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
            for task in pending:
                task.cancel()

    def close(self) -> None:
        if self._stop is not None:
            self._loop.call_soon_threadsafe(self._stop.set)
        self._thread.join(timeout=10)
