"""A raw TCP endpoint: one client at a time gets the UART's bytes both ways, unchanged.

A second client while one is connected gets :data:`BUSY_MESSAGE` (one line of text); the
connection stays open until the client closes it, at most :data:`REFUSE_LINGER_S`, so that
the line can be read (pyserial's clients raise at the end of a connection, losing what they
have not read yet), then the server closes it. A client that has just disconnected may still
be in the middle of being noticed, so a newcomer waits up to :data:`HANDOVER_S` for the old
session to end before it is refused. Board bytes while no client is connected are discarded
and counted, as on a cable with nothing at the other end. A session ends (and frees the
slot) whatever happens in its reader, an internal error included.

Neither raw TCP nor RFC 2217 has any authentication: an endpoint bound to an address other
than a loopback one (127.0.0.0/8, ::1), all interfaces (0.0.0.0, ::) included, lets anyone
who can reach the machine drive the board, and :meth:`TcpEndpoint.exposure` says so (serve
warns at the start and in its summary). The address judged is the one the socket is bound
to, so a host name counts for what it resolved to.
"""

from __future__ import annotations

import contextlib
import ipaddress
import select
import socket
import threading

from al5d_fw.link.endpoint import POLL_S, Endpoint, Inbox, OutputQueue, start_thread
from al5d_fw.link.pacing import wall_clock
from al5d_fw.port_url import BUSY_PREFIX

BUSY_MESSAGE = BUSY_PREFIX + b": another client is connected to the board\r\n"
"""What a second client reads before the server closes its connection (the host client
recognises it by :data:`~al5d_fw.port_url.BUSY_PREFIX`)."""
HANDOVER_S = 0.5
"""How long a new client waits for the previous one's disconnection to be noticed, seconds."""
REFUSE_LINGER_S = 1.0
"""How long a refused client may keep its connection after the busy line, seconds."""
SEND_TIMEOUT_S = 1.0
"""How long a send to a refused client may block, seconds."""
RECV_BYTES = 4096


def format_address(address: tuple[str, int]) -> str:
    """``host:port`` (IPv6 hosts in brackets)."""
    host, port = address
    return f"[{host}]:{port}" if ":" in host else f"{host}:{port}"


def is_loopback(host: str) -> bool:
    """``host`` (a bound socket's address) is a loopback address: 127.0.0.0/8 or ::1 (an
    IPv4-mapped IPv6 address counts as its IPv4 address); anything else, or no address, is
    reachable from elsewhere."""
    try:
        address = ipaddress.ip_address(host)
    except ValueError:
        return False
    if isinstance(address, ipaddress.IPv6Address) and address.ipv4_mapped is not None:
        return address.ipv4_mapped.is_loopback
    return address.is_loopback


def listen(address: tuple[str, int]) -> tuple[socket.socket, tuple[str, int]]:
    """A socket listening on ``address`` (host, port; port 0: any free one; IPv6 for a
    host with a colon) and the address it is bound to; OSError when it is taken."""
    host, port = address
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    listener = socket.create_server((host, port), family=family)
    bound = listener.getsockname()
    return listener, (str(bound[0]), int(bound[1]))


def exposed_on(host: str) -> str | None:
    """Where a socket bound to ``host`` can be reached from other machines: "all network
    interfaces", "the network address HOST", or None for a loopback address."""
    if is_loopback(host):
        return None
    try:
        everywhere = ipaddress.ip_address(host).is_unspecified
    except ValueError:
        everywhere = False
    return "all network interfaces" if everywhere else f"the network address {host}"


def exposure_warning(subject: str, host: str, anyone_can: str, unguarded: str) -> str | None:
    """The warning for ``subject`` bound to ``host`` when other machines can reach it (None
    on a loopback address): what anyone can then do, and what has no authentication."""
    where = exposed_on(host)
    if where is None:
        return None
    return (
        f"{subject} listens on {where}: anyone who can reach this machine can {anyone_can}; "
        f"{unguarded} has no authentication (bind to 127.0.0.1 or [::1] to keep it on this "
        "machine)"
    )


class Session:
    """One connected client: a reader thread (host bytes to the endpoint) and an output
    queue (board bytes to the client). Subclasses change the byte encoding both ways."""

    def __init__(self, endpoint: TcpEndpoint, conn: socket.socket, peer: str) -> None:
        self.endpoint = endpoint
        self.conn = conn
        self.peer = peer
        self._ended = threading.Event()
        conn.settimeout(None)  # the writer may wait for a slow client; the reader polls
        conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.output = OutputQueue(conn.sendall, self._failed, f"{endpoint.kind} writer {peer}")
        self._reader: threading.Thread | None = None
        self.begin()

    def start(self) -> None:
        """Start reading (once the endpoint sends board bytes to this session)."""
        self._reader = start_thread(self._read_loop, f"{self.endpoint.kind} reader {self.peer}")

    def begin(self) -> None:
        """Called once the output queue exists, before the first byte is read."""

    def decode(self, data: bytes) -> bytes:
        """Bytes from the client -> host bytes for the UART."""
        return data

    def encode(self, data: bytes) -> bytes:
        """Board bytes -> bytes to the client."""
        return data

    def send_board_bytes(self, data: bytes) -> None:
        """Queue board bytes for the client."""
        self.output.push(self.encode(data))

    def _read_loop(self) -> None:
        """Read until the session ends; it always ends here too, so the slot is freed."""
        why = "closed by the server"
        try:
            why = self._read_until_end()
        except Exception as error:  # a fault of ours must not keep the slot taken
            why = f"dropped after an internal error ({error!r})"
        finally:
            self.end(why)

    def _read_until_end(self) -> str:
        """Client bytes to the endpoint until the client goes or the server stops; why."""
        while not self._ended.is_set():
            try:
                ready, _, _ = select.select([self.conn], [], [], POLL_S)
                if not ready:
                    self.idle()
                    continue
                data = self.conn.recv(RECV_BYTES)
            except (OSError, ValueError) as error:
                return f"connection error: {error}"
            if not data:
                return "disconnected"
            if not self.endpoint.feed(self.decode(data)):
                break
        return "closed by the server"

    def idle(self) -> None:
        """Called when no byte came for a poll period."""

    def _failed(self, error: OSError) -> None:
        self.end(f"connection error: {error}")

    def end(self, why: str) -> None:
        """Close the connection (once) and tell the endpoint."""
        if self._ended.is_set():
            return
        self._ended.set()
        self.output.stop()
        _close_socket(self.conn)
        self.endpoint.session_ended(self, why)

    def join(self, timeout: float) -> None:
        """Wait for the reader and writer threads."""
        self.output.join(timeout)
        if self._reader is not None and self._reader is not threading.current_thread():
            self._reader.join(timeout)


def _close_socket(conn: socket.socket) -> None:
    with contextlib.suppress(OSError):
        conn.shutdown(socket.SHUT_RDWR)
    conn.close()


class TcpEndpoint(Endpoint):
    """A TCP server on ``address`` (port 0: any free port) for one client at a time."""

    kind = "tcp"
    protocol = "raw TCP"
    """The protocol's name in messages."""
    session_class: type[Session] = Session

    def __init__(self, inbox: Inbox, address: tuple[str, int]) -> None:
        super().__init__(inbox)
        self.requested = address
        self.address: tuple[str, int] | None = None
        self.clients = 0
        self.refused = 0
        self._listener: socket.socket | None = None
        self._session: Session | None = None
        self._lock = threading.Condition()
        self._acceptor: threading.Thread | None = None

    def open(self) -> None:
        """Bind and listen (OSError when the address is taken or not local)."""
        listener, self.address = listen(self.requested)
        listener.settimeout(POLL_S)
        self._listener = listener
        self._acceptor = start_thread(self._accept_loop, f"{self.kind} accept")

    def describe(self) -> str:
        """``tcp 127.0.0.1:5000``."""
        assert self.address is not None
        return f"{self.kind} {format_address(self.address)}"

    def exposure(self) -> str | None:
        """A warning when the bound address is not a loopback one (None when it is)."""
        assert self.address is not None
        return exposure_warning(
            self.describe(),
            self.address[0],
            "connect and drive the emulated board (send it commands, read its replies)",
            self.protocol,
        )

    def option(self) -> str:
        """``--tcp HOST:PORT``."""
        return f"--{self.kind} {format_address(self.requested)}"

    def _accept_loop(self) -> None:
        listener = self._listener
        assert listener is not None
        while not self._closed.is_set():
            try:
                conn, peer = listener.accept()
            except TimeoutError:
                continue
            except OSError:
                return
            self._admit(conn, format_address((str(peer[0]), int(peer[1]))))

    def _admit(self, conn: socket.socket, peer: str) -> None:
        with self._lock:
            self._lock.wait_for(lambda: self._session is None, HANDOVER_S)
            if self._session is None and not self._closed.is_set():
                try:
                    session = self.session_class(self, conn, peer)
                except OSError as error:  # gone before its session could start
                    _close_socket(conn)
                    self.note(f"client {peer} lost at once: {error}")
                    return
                self.clients += 1
                self._session = session
                self.note(f"client {peer} connected", annotate=True)
                session.start()
                return
            self.refused += 1
        self.note(f"refused client {peer}: another client is connected")
        start_thread(lambda: self._refuse_quietly(conn), f"{self.kind} refusal {peer}")

    def _refuse_quietly(self, conn: socket.socket) -> None:
        """:meth:`refuse` in a thread of its own; a client that has gone is no error."""
        with contextlib.suppress(OSError):
            conn.settimeout(SEND_TIMEOUT_S)
            self.refuse(conn)
        _close_socket(conn)

    def refuse(self, conn: socket.socket) -> None:
        """Tell a client that came while another is connected (OSError if it has gone):
        the busy line, then :meth:`linger`."""
        conn.sendall(BUSY_MESSAGE)
        self.linger(conn)

    def linger(self, conn: socket.socket) -> None:
        """Wait until the client closes ``conn`` (what it sends is dropped), at most
        :data:`REFUSE_LINGER_S` or until the endpoint closes."""
        deadline = wall_clock() + REFUSE_LINGER_S
        while not self._closed.is_set() and wall_clock() < deadline:
            ready, _, _ = select.select([conn], [], [], POLL_S)
            if ready and not conn.recv(RECV_BYTES):
                return

    def session_ended(self, session: Session, why: str) -> None:
        """A session's connection closed (``why``)."""
        with self._lock:
            if self._session is session:
                self._session = None
                self.discarded += session.output.discarded
            self._lock.notify_all()
        if not self._closed.is_set():
            self.note(f"client {session.peer} {why}", annotate=True)

    def dropped(self) -> int:
        """Board bytes discarded: with no client, and by slow clients' queues."""
        session = self._session
        return self.discarded + (0 if session is None else session.output.discarded)

    def extra_report(self) -> str:
        """``; N clients, M refused``."""
        return f"; {self.clients} clients, {self.refused} refused"

    def write(self, data: bytes) -> None:
        """To the connected client, or discarded (counted) when there is none."""
        session = self._session
        if session is None:
            self.discarded += len(data)
            return
        self.bytes_out += len(data)
        session.send_board_bytes(data)

    def close(self) -> None:
        """Stop accepting, end the session, wait for the threads."""
        self._closed.set()
        if self._listener is not None:
            self._listener.close()
        if self._acceptor is not None:
            self._acceptor.join(2 * POLL_S + HANDOVER_S)
        session = self._session
        if session is not None:
            session.end("closed by the server")
            session.join(1.0)
