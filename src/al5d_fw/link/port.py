"""An existing serial port as the endpoint (``serve --port URL``, issue 9).

Any pyserial URL or device name (``COM5``, ``/dev/ttyUSB0``, a socat pty link,
``socket://host:port``) opened at 57600 8N1 with no flow control (``socket://`` and
``rfc2217://`` URLs are checked first: :func:`~al5d_fw.port_url.check_url`). Opening
asserts DTR and RTS, as pyserial does for every port it opens (on Linux the kernel too);
serve never changes them afterwards and ignores the incoming modem lines.

When the port fails (a USB adapter unplugged, the other end of a virtual pair gone) the
endpoint says so, closes it and tries to open it again every :data:`REOPEN_S` seconds until
it is back; board bytes meanwhile are discarded and counted. The other end's line settings
cannot be seen through a port, so they are not watched.
"""

from __future__ import annotations

import contextlib
import threading

import serial

from al5d_fw.errors import Al5dError
from al5d_fw.link.endpoint import BOARD_LINE, POLL_S, Endpoint, Inbox, OutputQueue, start_thread
from al5d_fw.port_url import check_url

REOPEN_S = 0.5
"""Pause between attempts to open a port that has gone, seconds."""


class PortOpenError(Al5dError, OSError):
    """The port cannot be opened at start."""


def open_port(url: str) -> serial.Serial:
    """``url`` opened at 57600 8N1, no flow control (DTR and RTS asserted), a read timeout
    of :data:`POLL_S`; ValueError for a malformed ``socket://`` or ``rfc2217://`` URL."""
    check_url(url)
    return serial.serial_for_url(
        url,
        baudrate=BOARD_LINE.baudrate,
        bytesize=serial.EIGHTBITS,
        parity=serial.PARITY_NONE,
        stopbits=serial.STOPBITS_ONE,
        timeout=POLL_S,
        xonxoff=False,
        rtscts=False,
        dsrdtr=False,
    )


class SerialPortEndpoint(Endpoint):
    """The board's UART joined to the serial port ``url``."""

    kind = "port"

    def __init__(self, inbox: Inbox, url: str, reopen_interval: float = REOPEN_S) -> None:
        super().__init__(inbox)
        self.url = url
        self.reopen_interval = reopen_interval
        self.losses = 0
        self._lock = threading.Lock()
        self._port: serial.Serial | None = None
        self._output: OutputQueue | None = None
        self._reader: threading.Thread | None = None

    def open(self) -> None:
        """Open the port (PortOpenError when it cannot be) and start the threads."""
        try:
            port = open_port(self.url)
        except (serial.SerialException, OSError, ValueError) as error:
            reason = getattr(error, "strerror", None) or str(error)
            raise PortOpenError(reason) from error
        self._attach(port)
        self._reader = start_thread(self._read_loop, f"port reader {self.url}")

    def describe(self) -> str:
        """``port COM5``."""
        return f"{self.kind} {self.url}"

    def option(self) -> str:
        """``--port URL``."""
        return f"--port {self.url}"

    def _attach(self, port: serial.Serial) -> None:
        def send(data: bytes) -> None:
            try:
                port.write(data)
            except (TypeError, ValueError, AttributeError) as error:  # closed meanwhile
                raise OSError(str(error) or type(error).__name__) from error

        output = OutputQueue(send, self._write_failed, f"port writer {self.url}")
        with self._lock:
            self._port, self._output = port, output

    def _detach(self, why: str) -> None:
        """Close a failed port (once per failure) and say so."""
        with self._lock:
            port, output = self._port, self._output
            self._port = self._output = None
        if port is None or output is None:
            return
        output.stop()
        self.discarded += output.discarded
        _close_quietly(port)
        if not self._closed.is_set():
            self.losses += 1
            self.note(f"{self.url} lost ({why}); reopening every {self.reopen_interval:g} s", True)

    def _write_failed(self, error: OSError) -> None:
        self._detach(str(error))

    def _read_loop(self) -> None:
        while not self._closed.is_set():
            port = self._port
            if port is None:
                self._reopen()
                continue
            try:
                data = port.read(max(1, port.in_waiting))
            except (serial.SerialException, OSError, TypeError, ValueError) as error:
                self._detach(str(error) or type(error).__name__)
                continue
            if data and not self.feed(bytes(data)):
                return

    def _reopen(self) -> None:
        if self._closed.wait(self.reopen_interval):
            return
        try:
            port = open_port(self.url)
        except (serial.SerialException, OSError, ValueError):
            return
        self._attach(port)
        self.note(f"{self.url} is back", annotate=True)

    def dropped(self) -> int:
        """Board bytes discarded: while the port was gone, and by a full writer queue."""
        output = self._output
        return self.discarded + (0 if output is None else output.discarded)

    def extra_report(self) -> str:
        """``; lost N times``."""
        return f"; lost {self.losses} times"

    def write(self, data: bytes) -> None:
        """To the port's writer thread; discarded (counted) while the port is gone."""
        output = self._output
        if output is None:
            self.discarded += len(data)
            return
        self.bytes_out += len(data)
        output.push(data)

    def close(self) -> None:
        """Stop the threads and close the port."""
        self._closed.set()
        if self._reader is not None:
            self._reader.join(2 * POLL_S + self.reopen_interval)
        with self._lock:
            port, output = self._port, self._output
            self._port = self._output = None
        if output is not None:
            output.stop()
            output.join(1.0)
            self.discarded += output.discarded
        if port is not None:
            _close_quietly(port)


def _close_quietly(port: serial.Serial) -> None:
    with contextlib.suppress(serial.SerialException, OSError):
        port.close()
