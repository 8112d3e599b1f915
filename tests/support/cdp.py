"""Debian's headless chromium driven over the DevTools protocol (aiohttp's websocket client):
enough to open a page, evaluate JavaScript in it and take a screenshot while it is live."""

from __future__ import annotations

import asyncio
import base64
import itertools
import json
import re
import shutil
import subprocess
import tempfile

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
         "--disable-background-networking", "--no-first-run", "--no-default-browser-check",
         "--disable-extensions", "--mute-audio", "--hide-scrollbars"]


class Browser:
    """``async with Browser() as b: page = await b.open(url); await page.eval(js)``."""

    def __init__(self, width: int = 1200, height: int = 900):
        self.size = (width, height)
        self._ids = itertools.count(1)
        self._pending: dict[int, asyncio.Future] = {}

    async def __aenter__(self) -> "Browser":
        import aiohttp

        self._profile = tempfile.TemporaryDirectory(prefix="vl-chromium-")
        self.proc = subprocess.Popen(
            [CHROMIUM, *FLAGS, f"--window-size={self.size[0]},{self.size[1]}",
             "--remote-debugging-port=0", f"--user-data-dir={self._profile.name}",
             "about:blank"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        url = await asyncio.get_running_loop().run_in_executor(None, self._devtools_url)
        self._http = aiohttp.ClientSession()
        self.ws = await self._http.ws_connect(url, max_msg_size=0)
        self._reader = asyncio.create_task(self._read())
        return self

    def _devtools_url(self) -> str:
        for line in self.proc.stderr:
            found = re.search(rb"DevTools listening on (ws://\S+)", line)
            if found:
                return found.group(1).decode()
        raise RuntimeError("chromium never said where its DevTools listen")

    async def _read(self) -> None:
        async for msg in self.ws:
            data = json.loads(msg.data)
            future = self._pending.pop(data.get("id"), None)
            if future is not None and not future.done():
                future.set_result(data)

    async def send(self, method: str, session: str | None = None, **params) -> dict:
        n = next(self._ids)
        future = asyncio.get_running_loop().create_future()
        self._pending[n] = future
        msg = {"id": n, "method": method, "params": params}
        if session is not None:
            msg["sessionId"] = session
        await self.ws.send_str(json.dumps(msg))
        reply = await asyncio.wait_for(future, 30)
        if "error" in reply:
            raise RuntimeError(f"{method}: {reply['error']}")
        return reply["result"]

    async def open(self, url: str) -> "Page":
        target = (await self.send("Target.createTarget", url=url))["targetId"]
        session = (await self.send("Target.attachToTarget", targetId=target,
                                   flatten=True))["sessionId"]
        await self.send("Emulation.setDeviceMetricsOverride", session, width=self.size[0],
                        height=self.size[1], deviceScaleFactor=1, mobile=False)
        return Page(self, session)

    async def __aexit__(self, *exc) -> None:
        self._reader.cancel()
        await self.ws.close()
        await self._http.close()
        self.proc.kill()
        self.proc.wait(timeout=30)
        self.proc.stderr.close()
        self._profile.cleanup()


class Page:
    def __init__(self, browser: Browser, session: str):
        self.browser = browser
        self.session = session

    async def eval(self, expression: str):
        result = await self.browser.send("Runtime.evaluate", self.session,
                                         expression=expression, returnByValue=True)
        return result["result"].get("value")

    async def screenshot_png(self) -> bytes:
        shot = await self.browser.send("Page.captureScreenshot", self.session, format="png")
        return base64.b64decode(shot["data"])
