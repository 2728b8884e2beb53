"""UDP transport of the OBU<->RSU link: socket endpoint, secure link, segment reassembly, and
the link's addresses (``host:port``, the RSU's default port). The secure link runs over the MQTT
endpoint of :mod:`.mqtt` just as well.

Nothing here imports rospy; payloads are opaque bytes.
"""

import select
import socket
import threading
import time
from collections import OrderedDict
from typing import Callable, Dict, List, Optional, Tuple

from v2x_perception.link.envelope import (OVERHEAD_BYTES, UDP_MAX_BYTES, Envelope, Reason,
                                         SecurityPolicy, encode)
from v2x_perception.link.security import Signer

Address = Tuple[str, int]

#: The RSU's UDP port unless configured.
DEFAULT_PORT = 47000


def format_address(addr) -> str:
    """"host:port" of a UDP address, "mqtt:topic" of an MQTT one (:mod:`.mqtt`)."""
    return '%s:%s' % tuple(addr) if isinstance(addr, (tuple, list)) and len(addr) == 2 else str(addr)


def parse_address(text, default_port=DEFAULT_PORT) -> Address:
    """"host:port" or "host" -> (host, port)."""
    host, _, port = str(text).rpartition(':')
    if not host:
        return str(text), default_port
    return host, int(port)


class UdpEndpoint:
    """A bound UDP socket with bounded, timed receives.

    :param host: address to bind ("127.0.0.1", "0.0.0.0", ...).
    :param port: port to bind, 0 for an ephemeral one (see :attr:`address`).
    :param max_bytes: receive buffer; longer datagrams are reported with their true length
        truncated to ``max_bytes + 1`` so the caller can count them as oversized.
    """

    def __init__(self, host: str = '127.0.0.1', port: int = 0, max_bytes: int = UDP_MAX_BYTES):
        self.max_bytes = max_bytes
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        # No SO_REUSEADDR: on Linux two UDP sockets with it share a port and the newer one
        # silently gets every datagram (a second RSU, or an ephemeral bind that lands on the
        # port); without it the bind fails with EADDRINUSE. UDP has no TIME_WAIT to wait out.
        # A larger kernel buffer absorbs bursts (many OBUs at one cycle boundary).
        try:
            self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 * 1024 * 1024)
        except OSError:
            pass
        try:
            self.sock.bind((host, port))
        except OSError as e:
            self.sock.close()
            raise OSError(e.errno, 'cannot bind udp %s:%d: %s' % (host, port, e.strerror))
        self.sock.setblocking(False)

    @classmethod
    def from_socket(cls, sock: socket.socket, max_bytes: int = UDP_MAX_BYTES) -> 'UdpEndpoint':
        """Wrap an already bound socket (e.g. inherited by a child process)."""
        endpoint = cls.__new__(cls)
        endpoint.max_bytes = max_bytes
        endpoint.sock = sock
        sock.setblocking(False)
        return endpoint

    @property
    def address(self) -> Address:
        return self.sock.getsockname()

    def fileno(self) -> int:
        return self.sock.fileno()

    def send(self, data: bytes, addr: Address) -> bool:
        """Send one datagram; False (never an exception) if the OS refused it."""
        try:
            self.sock.sendto(data, addr)
            return True
        except OSError:
            return False

    def recv(self, timeout_s: float) -> Optional[Tuple[bytes, Address]]:
        """One datagram, or None after ``timeout_s``."""
        try:
            ready, _, _ = select.select([self.sock], [], [], max(timeout_s, 0.0))
            if not ready:
                return None
            # +1 so an oversized datagram is recognisable after the kernel truncated it.
            return self.sock.recvfrom(self.max_bytes + 1)
        except (OSError, ValueError):
            return None

    def close(self):
        try:
            self.sock.close()
        except OSError:
            pass


#: What a pending segment is charged besides its payload (the envelope object) [bytes].
SEGMENT_COST_BYTES = 256


class _Pending:
    """The segments of one list received so far."""

    __slots__ = ('created', 'parts', 'bytes')

    def __init__(self, created: float):
        self.created = created
        self.parts: Dict[int, Envelope] = {}
        self.bytes = 0


class SegmentAssembler:
    """Reassembles lists that were split into segments.

    The segments of one list carry consecutive sequence numbers and the same segment count, so
    ``(sequence - segment, segment_count)`` identifies the list; it is complete when every index
    ``0 .. segment_count-1`` is there (segments that claim another count belong to another list,
    never to this one). Incomplete lists are dropped, each counted once:

    * once ``max_pending`` newer lists of the same (station, type) are in progress
      (:attr:`incomplete`);
    * once older than ``max_age_s`` (:attr:`expired`);
    * the oldest lists of a station once its pending bytes (payloads, plus
      :data:`SEGMENT_COST_BYTES` per segment for the rest) exceed ``max_station_bytes``, and
      the oldest of all once all pending bytes (:attr:`pending_bytes`) exceed
      ``max_total_bytes`` (:attr:`over_budget`); a list larger than the budget never completes.

    Pending segments keep only their payload and metadata (the signed bytes and the signature,
    a second copy, are dropped once authenticated).

    :param clock: monotonic time source [s]; injectable for tests.
    """

    def __init__(self, max_pending: int = 4, max_station_bytes: int = 8 << 20,
                 max_total_bytes: int = 64 << 20, max_age_s: float = 1.0,
                 clock: Callable[[], float] = time.monotonic):
        self.max_pending = max_pending
        self.max_station_bytes = max_station_bytes
        self.max_total_bytes = max_total_bytes
        self.max_age_s = max_age_s
        self.clock = clock
        self.incomplete = 0
        self.expired = 0
        self.over_budget = 0
        self.pending_bytes = 0
        # (station, type, first sequence, count) -> segments, oldest first
        self._lists: 'OrderedDict[Tuple[int, int, int, int], _Pending]' = OrderedDict()
        # station -> its lists' keys, oldest first (a few: max_pending + 1 per type)
        self._by_station: Dict[int, 'OrderedDict[Tuple[int, int, int, int], None]'] = {}
        self._station_bytes: Dict[int, int] = {}

    def _drop(self, key: Tuple[int, int, int, int]):
        pending = self._lists.pop(key)
        station = key[0]
        keys = self._by_station[station]
        del keys[key]
        self.pending_bytes -= pending.bytes
        self._station_bytes[station] -= pending.bytes
        if not keys:
            del self._by_station[station], self._station_bytes[station]

    def expire(self, now: Optional[float] = None):
        """Drop (and count) the lists older than ``max_age_s``."""
        now = self.clock() if now is None else now
        while self._lists:
            key, pending = next(iter(self._lists.items()))
            if now - pending.created <= self.max_age_s:
                break
            self._drop(key)
            self.expired += 1

    @property
    def pending_lists(self) -> int:
        return len(self._lists)

    def add(self, env: Envelope) -> Optional[List[Envelope]]:
        """Add an accepted envelope; returns all segments of its list once complete, else None."""
        if not 0 <= env.segment < env.segment_count:
            raise ValueError('segment %d of %d' % (env.segment, env.segment_count))
        env.signed_bytes = env.signature = b''  # authenticated: the payload is enough
        if env.segment_count == 1:
            return [env]
        now = self.clock()
        self.expire(now)
        station = env.station_id
        key = (station, int(env.msg_type), env.sequence - env.segment, env.segment_count)
        pending = self._lists.get(key)
        if pending is None:
            pending = self._lists[key] = _Pending(now)
            keys = self._by_station.setdefault(station, OrderedDict())
            keys[key] = None
            self._station_bytes.setdefault(station, 0)
            same = [k for k in keys if k[:2] == key[:2]]
            while len(same) > self.max_pending:  # the lowest sequence is the oldest list
                oldest = min(same, key=lambda k: k[2])
                same.remove(oldest)
                self._drop(oldest)
                self.incomplete += 1
            if key not in self._lists:
                return None
        old = pending.parts.get(env.segment)
        grow = len(env.payload) + SEGMENT_COST_BYTES - (
            len(old.payload) + SEGMENT_COST_BYTES if old is not None else 0)
        pending.parts[env.segment] = env
        pending.bytes += grow
        self.pending_bytes += grow
        self._station_bytes[station] += grow
        while self._station_bytes.get(station, 0) > self.max_station_bytes:
            self._drop(next(iter(self._by_station[station])))
            self.over_budget += 1
        while self.pending_bytes > self.max_total_bytes:
            self._drop(next(iter(self._lists)))
            self.over_budget += 1
        if key not in self._lists:
            return None
        if len(pending.parts) == env.segment_count:  # indices are < count: all of them
            self._drop(key)
            return [pending.parts[i] for i in range(env.segment_count)]
        return None


class FailureBudget:
    """Token bucket per source address for failed signature verifications.

    A forged datagram (fresh, addressed to us, from a trusted id, wrong signature) passes every
    cheap check and costs one ECDSA verification (70-90 us): a flood of them from one address
    would take the receiving core. Each source may fail ``burst`` verifications at once and
    ``rate_per_s`` per second after that; beyond, its datagrams are dropped unverified
    (``verify_budget``) until it has budget again. Valid datagrams cost nothing. A flood with
    spoofed source addresses spreads over many buckets (``max_sources``, least recently used
    evicted) and is bounded by them; one that spoofs a real vehicle's address can delay that
    vehicle's lists (UDP without source authentication cannot tell them apart).
    """

    def __init__(self, rate_per_s: float = 50.0, burst: float = 100.0, max_sources: int = 4096,
                 clock_s: Callable[[], float] = time.monotonic):
        self.rate_per_s, self.burst, self.max_sources = float(rate_per_s), float(burst), max_sources
        self.clock_s = clock_s
        self._buckets: 'OrderedDict[Address, Tuple[float, float]]' = OrderedDict()

    def _level(self, addr, now):
        level, t = self._buckets.get(addr, (self.burst, now))
        return min(self.burst, level + (now - t) * self.rate_per_s)

    def allows(self, addr: Address) -> bool:
        """True while ``addr`` has budget for one more failed verification."""
        if addr not in self._buckets:
            return True
        return self._level(addr, self.clock_s()) >= 1.0

    def charge(self, addr: Address):
        """One failed verification from ``addr``."""
        now = self.clock_s()
        self._buckets[addr] = (self._level(addr, now) - 1.0, now)
        self._buckets.move_to_end(addr)
        while len(self._buckets) > self.max_sources:
            self._buckets.popitem(last=False)


class SecureLink:
    """Signs, sends, receives and authenticates envelopes over one :class:`UdpEndpoint` (or
    :class:`~.mqtt.MqttEndpoint`).

    :param endpoint: the bound socket (or the broker connection).
    :param station_id: this station's id (envelope ``station_id`` of everything sent).
    :param signer: this station's key, None to send unsigned (tests only).
    :param policy: receive-side checks and counters.
    :param clock_ns: time source [ns since the epoch]; injectable for tests.
    """

    def __init__(self, endpoint: UdpEndpoint, station_id: int, signer: Optional[Signer],
                 policy: SecurityPolicy, max_bytes: int = UDP_MAX_BYTES,
                 clock_ns: Callable[[], int] = time.time_ns):
        self.endpoint = endpoint
        self.station_id = station_id
        self.signer = signer
        self.policy = policy
        self.max_bytes = min(max_bytes, UDP_MAX_BYTES)
        self.clock_ns = clock_ns
        self.assembler = SegmentAssembler()
        # Start the sequence at the time in microseconds so that a restarted station continues
        # above the numbers receivers have already seen (no replay rejects after a restart).
        self._sequence = clock_ns() // 1000
        self._lock = threading.Lock()
        self.sent_datagrams = 0
        self.sent_bytes = 0
        self.send_errors = 0
        self.receive_errors = 0  # datagrams whose handling raised (a bug, never the caller's)
        self.failure_budget = FailureBudget()

    @property
    def max_payload_bytes(self) -> int:
        return self.max_bytes - OVERHEAD_BYTES

    def next_sequences(self, count: int) -> int:
        with self._lock:
            first = self._sequence
            self._sequence += count
            return first

    def send(self, msg_type: int, payloads: List[bytes], addr: Address, destination_id: int = 0,
             type_hash: int = 0) -> bool:
        """Send ``payloads`` as the segments of one list (consecutive sequence numbers)."""
        if not payloads or len(payloads) > 255:
            raise ValueError('1..255 segments, got %d' % len(payloads))
        first = self.next_sequences(len(payloads))
        now = self.clock_ns()
        ok = True
        for i, payload in enumerate(payloads):
            data = encode(Envelope(msg_type=msg_type, station_id=self.station_id,
                                   sequence=first + i, timestamp_ns=now, payload=payload,
                                   destination_id=destination_id, segment=i,
                                   segment_count=len(payloads), type_hash=type_hash),
                          self.signer, self.max_bytes)
            sent = self.endpoint.send(data, addr)
            with self._lock:  # counted from several sending threads
                if sent:
                    self.sent_datagrams += 1
                    self.sent_bytes += len(data)
                else:
                    self.send_errors += 1
            ok = ok and sent
        return ok

    def broadcast(self, msg_type: int, payload: bytes, addrs: List[Address],
                  type_hash: int = 0) -> int:
        """Send one datagram (destination 0 = any, one sequence number, one signature) to every
        address in ``addrs`` (each receiver's replay window sees it once); returns the number
        of successful sends."""
        data = encode(Envelope(msg_type=msg_type, station_id=self.station_id,
                               sequence=self.next_sequences(1), timestamp_ns=self.clock_ns(),
                               payload=payload, type_hash=type_hash), self.signer, self.max_bytes)
        ok = 0
        for addr in addrs:
            sent = self.endpoint.send(data, addr)
            with self._lock:
                if sent:
                    self.sent_datagrams += 1
                    self.sent_bytes += len(data)
                else:
                    self.send_errors += 1
            ok += sent
        return ok

    def poll(self, timeout_s: float,
             on_reject: Optional[Callable[[Reason, str, Address], None]] = None,
             max_datagrams: int = 1000) -> List[Tuple[List[Envelope], Address]]:
        """Receive for up to ``timeout_s`` (returns as soon as something complete arrived).

        :returns: complete lists of accepted envelopes with the sender address.
        """
        out = []
        deadline = time.monotonic() + timeout_s
        self.assembler.expire()
        for _ in range(max_datagrams):
            remaining = deadline - time.monotonic() if not out else 0.0
            got = self.endpoint.recv(remaining)
            if got is None:
                break
            data, addr = got
            try:  # whatever a datagram holds, it must not end the receiver: counted
                if not self.failure_budget.allows(addr):
                    self.policy.count(Reason.VERIFY_BUDGET)
                    if on_reject is not None:
                        on_reject(Reason.VERIFY_BUDGET, 'too many failed signatures', addr)
                    continue
                reason, env, detail = self.policy.receive(data, self.clock_ns(), self.max_bytes)
                if reason == Reason.FORGED:
                    self.failure_budget.charge(addr)
                if env is None:
                    if on_reject is not None:
                        on_reject(reason, detail, addr)
                    continue
                segments = self.assembler.add(env)
            except Exception:
                self.receive_errors += 1
                continue
            if segments is not None:
                out.append((segments, addr))
        return out
