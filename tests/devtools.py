"""Headless Chromium driven through the DevTools protocol, standard library only.

``--remote-debugging-pipe`` makes Chromium read commands from its fd 3 and write replies
and events to its fd 4, each message one JSON object ended by a NUL byte. A ``Browser``
starts it on a page, attaches to that page's target (a flat session) and offers what the
playground's tests need: evaluate JavaScript, type (``Input.insertText`` and
``Input.dispatchKeyEvent``, so the page sees real key and input events), navigate and
reload, and screenshot an element. Every wait is bounded by a deadline: a page that never
answers fails the test with a TimeoutError, it never hangs.
"""

from __future__ import annotations

import base64
import fcntl
import io
import json
import os
import select
import subprocess
import time
from pathlib import Path
from typing import Any

import numpy as np

TIMEOUT = 60.0  # seconds any one command or wait may take


class DevToolsError(RuntimeError):
    """A command the browser answered with an error, or a script that threw."""


class Browser:
    """One headless Chromium and its first page, closed on exit of a ``with`` block.

    Parameters
    ----------
    exe : str
        The chromium executable.
    flags : list of str
        Its command-line flags (headless, the GL backend, ...).
    profile : Path
        The user data directory: a fresh one is a fresh localStorage.
    url : str
        The page to open.
    """

    def __init__(self, exe: str, flags: list[str], profile: Path, url: str) -> None:
        to_browser, self._commands = os.pipe()  # Chromium reads fd 3
        self._replies, from_browser = os.pipe()  # Chromium writes fd 4
        # above 4, so that moving them to 3 and 4 in the child cannot overwrite either
        high = [fcntl.fcntl(fd, fcntl.F_DUPFD_CLOEXEC, 10) for fd in (to_browser, from_browser)]
        os.close(to_browser)
        os.close(from_browser)

        def plumb() -> None:  # in the child, before exec: the pipes at fds 3 and 4
            os.dup2(high[0], 3, inheritable=True)
            os.dup2(high[1], 4, inheritable=True)

        self.proc = subprocess.Popen(
            [exe, *flags, "--remote-debugging-pipe", f"--user-data-dir={profile}", "about:blank"],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            preexec_fn=plumb,
            close_fds=False,  # fds 3 and 4 must stay; Python's own fds are close-on-exec
        )
        for fd in high:
            os.close(fd)
        self._buffer = b""
        self._next = 0
        self.events: list[dict[str, Any]] = []
        self.session = ""
        try:
            self.session = self._attach()
            for domain in ("Page", "Runtime"):
                self.send(f"{domain}.enable")
            self.navigate(url)
        except BaseException:
            self.close()
            raise

    def __enter__(self) -> Browser:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """End Chromium (Browser.close, then a kill of this process if it is still there
        after 10 s) and close the pipes."""
        if self.proc.poll() is None:
            try:
                self.send("Browser.close", session="")
                self.proc.wait(timeout=10)
            except (OSError, DevToolsError, TimeoutError, subprocess.TimeoutExpired):
                self.proc.kill()
        self.proc.wait(timeout=TIMEOUT)
        for fd in (self._commands, self._replies):
            try:
                os.close(fd)
            except OSError:
                pass

    # -- the protocol ------------------------------------------------------------------
    def _message(self, deadline: float) -> dict[str, Any]:
        while b"\0" not in self._buffer:
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([self._replies], [], [], left)[0]:
                raise TimeoutError("chromium did not answer in time")
            chunk = os.read(self._replies, 1 << 20)
            if not chunk:
                raise DevToolsError("chromium closed the pipe (it exited)")
            self._buffer += chunk
        raw, self._buffer = self._buffer.split(b"\0", 1)
        message: dict[str, Any] = json.loads(raw)
        return message

    def send(self, method: str, session: str | None = None, **params: Any) -> dict[str, Any]:
        """Send one command (to the page's session unless ``session`` is given: "" is the
        browser's) and return its result; events that arrive meanwhile are kept."""
        self._next += 1
        message: dict[str, Any] = {"id": self._next, "method": method, "params": params}
        target = self.session if session is None else session
        if target:
            message["sessionId"] = target
        os.write(self._commands, json.dumps(message).encode() + b"\0")
        deadline = time.monotonic() + TIMEOUT
        while True:
            reply = self._message(deadline)
            if reply.get("id") == self._next:
                if "error" in reply:
                    raise DevToolsError(f"{method}: {reply['error']}")
                result: dict[str, Any] = reply.get("result", {})
                return result
            if "method" in reply:
                self.events.append(reply)

    def _attach(self) -> str:
        deadline = time.monotonic() + TIMEOUT
        while time.monotonic() < deadline:
            targets = self.send("Target.getTargets", session="")["targetInfos"]
            pages = [t for t in targets if t["type"] == "page"]
            if pages:
                reply = self.send(
                    "Target.attachToTarget", session="", targetId=pages[0]["targetId"], flatten=True
                )
                session: str = reply["sessionId"]
                return session
            time.sleep(0.1)
        raise TimeoutError("chromium opened no page")

    # -- what the tests do ---------------------------------------------------------------
    def evaluate(self, expression: str) -> Any:
        """The JSON value of a JavaScript expression in the page (promises awaited)."""
        reply = self.send(
            "Runtime.evaluate", expression=expression, returnByValue=True, awaitPromise=True
        )
        if "exceptionDetails" in reply:
            raise DevToolsError(f"{expression}: {reply['exceptionDetails']}")
        return reply["result"].get("value")

    def wait_for(self, expression: str, timeout: float = TIMEOUT) -> Any:
        """Poll ``expression`` until it is truthy; its value."""
        deadline = time.monotonic() + timeout
        while True:
            value = self.evaluate(expression)
            if value:
                return value
            if time.monotonic() > deadline:
                raise TimeoutError(f"still false after {timeout} s: {expression}")
            time.sleep(0.05)

    def navigate(self, url: str) -> None:
        """Open ``url`` and wait until it has loaded (a new document, not the last one's)."""
        self.evaluate("window.__left = true")
        self.send("Page.navigate", url=url)
        self.wait_for("!window.__left && document.readyState === 'complete'")

    def reload(self) -> None:
        """Reload the page and wait until the new document has loaded."""
        self.evaluate("window.__left = true")
        self.send("Page.reload", ignoreCache=True)
        self.wait_for("!window.__left && document.readyState === 'complete'")

    def type_text(self, text: str) -> None:
        """Type ``text`` where the focus is, as an IME commits it (one input event)."""
        self.send("Input.insertText", text=text)

    def press(self, key: str, code: str, keycode: int, text: str = "") -> None:
        """Press and release one key (e.g. "Backspace", "Backspace", 8; or "*", "Digit8",
        56, "*", whose ``text`` the key types)."""
        for kind in ("keyDown", "keyUp"):
            self.send(
                "Input.dispatchKeyEvent",
                type=kind,
                key=key,
                code=code,
                windowsVirtualKeyCode=keycode,
                nativeVirtualKeyCode=keycode,
                **({"text": text} if text and kind == "keyDown" else {}),
            )

    def screenshot(self, selector: str) -> np.ndarray:
        """(H, W, 3) uint8: a PNG screenshot of the element ``selector``'s content box
        (inside its border) at one device pixel per CSS pixel."""
        from PIL import Image as PILImage

        box = self.evaluate(
            f"(() => {{ const e = document.querySelector({json.dumps(selector)}), "
            "r = e.getBoundingClientRect(); "  # its content: inside the border
            "return [r.x + e.clientLeft, r.y + e.clientTop, e.clientWidth, e.clientHeight]; })()"
        )
        x, y, w, h = box
        png = self.send(
            "Page.captureScreenshot",
            format="png",
            clip={"x": x, "y": y, "width": w, "height": h, "scale": 1},
            captureBeyondViewport=True,
        )["data"]
        with PILImage.open(io.BytesIO(base64.b64decode(png))) as im:
            return np.asarray(im.convert("RGB"))
