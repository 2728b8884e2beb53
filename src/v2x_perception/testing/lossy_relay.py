"""A seeded lossy UDP relay for tests and demos: loss, duplication and reordering between an
OBU and the RSU (the link's own code lives in :mod:`v2x_perception.link`)."""

import heapq
import random
import select
import threading
import time
from typing import Callable, List, Optional, Tuple

from v2x_perception.link.envelope import UDP_MAX_BYTES
from v2x_perception.link.transport import Address, UdpEndpoint


class LossyRelay:
    """A bidirectional UDP relay that drops, duplicates and reorders datagrams (seeded).

    A client (an OBU) sends to :attr:`address`; the relay forwards to ``upstream`` (the RSU)
    from its own back socket, and forwards the upstream's replies to the last client address.

    :param upstream: where to forward the client's datagrams.
    :param loss: drop probability per datagram and direction.
    :param duplicate: probability a forwarded datagram is sent twice.
    :param reorder: probability a datagram is held back by a random delay up to ``max_delay_s``.
    :param seed: seeds the per-direction random generators (decisions per datagram index).
    :param tap: called as ``tap(direction, data)`` ("up"/"down") for every datagram received.
    """

    def __init__(self, upstream: Address, loss: float = 0.1, duplicate: float = 0.05,
                 reorder: float = 0.1, max_delay_s: float = 0.05, seed: int = 0,
                 host: str = '127.0.0.1', tap: Optional[Callable[[str, bytes], None]] = None):
        self.tap = tap
        self.upstream = upstream
        self.loss, self.duplicate, self.reorder, self.max_delay_s = (loss, duplicate, reorder,
                                                                     max_delay_s)
        self.front = UdpEndpoint(host, 0)
        self.back = UdpEndpoint(host, 0)
        self._rng = {'up': random.Random(seed * 2 + 1), 'down': random.Random(seed * 2 + 2)}
        self._client: Optional[Address] = None
        self._held: List[Tuple[float, int, str, bytes]] = []
        self._held_seq = 0
        self.stats = {'forwarded': 0, 'dropped': 0, 'duplicated': 0, 'delayed': 0}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name='lossy-relay', daemon=True)
        self._thread.start()

    @property
    def address(self) -> Address:
        return self.front.address

    def _forward(self, direction: str, data: bytes):
        if direction == 'up':
            self.back.send(data, self.upstream)
        elif self._client is not None:
            self.front.send(data, self._client)
        self.stats['forwarded'] += 1

    def _impair(self, direction: str, data: bytes, now: float):
        rng = self._rng[direction]
        if rng.random() < self.loss:
            self.stats['dropped'] += 1
            return
        copies = 2 if rng.random() < self.duplicate else 1
        if copies == 2:
            self.stats['duplicated'] += 1
        for _ in range(copies):
            if rng.random() < self.reorder:
                self.stats['delayed'] += 1
                self._held_seq += 1
                heapq.heappush(self._held, (now + rng.uniform(0.0, self.max_delay_s),
                                            self._held_seq, direction, data))
            else:
                self._forward(direction, data)

    def _run(self):
        socks = {self.front.sock: 'up', self.back.sock: 'down'}
        while not self._stop.is_set():
            now = time.monotonic()
            while self._held and self._held[0][0] <= now:
                _, _, direction, data = heapq.heappop(self._held)
                self._forward(direction, data)
            timeout = 0.02 if not self._held else max(0.0, min(0.02, self._held[0][0] - now))
            try:
                ready, _, _ = select.select(list(socks), [], [], timeout)
            except (OSError, ValueError):
                return
            for sock in ready:
                try:
                    data, addr = sock.recvfrom(UDP_MAX_BYTES + 1)
                except OSError:
                    continue
                direction = socks[sock]
                if self.tap is not None:
                    self.tap(direction, data)
                if direction == 'up':
                    self._client = addr
                self._impair(direction, data, time.monotonic())

    def close(self):
        self._stop.set()
        self._thread.join(timeout=2.0)
        self.front.close()
        self.back.close()
