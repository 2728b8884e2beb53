"""The receive side of a :class:`~.transport.SecureLink` in a child process.

A Python thread cannot take the RSU's receive load: every datagram needs the interpreter lock
a few times (select, recvfrom, hashing, verification), and while the fusion cycle runs it gets
it back only every switch interval (5 ms), so a hundred lists per cycle fall behind. The child
process receives, authenticates, reassembles and checks the object lists on the other core and
hands them over when the parent asks (once per cycle), the objects of all lists converted in
one pass to one set of columns (:func:`~.compact_codec.record_columns`) the parent only slices
(:func:`~.compact_codec.decode_columns`).

Parent side: :class:`ReceiverProcess` (no rospy). Child: ``python3 -m
v2x_perception.rsu.receiver_process CONFIG`` with the bound socket inherited as a file
descriptor; the child exits when its stdin closes (the parent ended).

Protocol: the parent writes one byte to the child's stdin to ask (the RSU asks at the end of a
cycle, so the answer is ready when the next one starts, and once more at its start for what
came in between); the child answers each byte on stdout with an 8-byte little-endian length
and a pickle of ``(items, columns, counters, rejects)``: ``items`` are the messages completed
since the last answer as ``(envelopes, address, parsed)``, of the object lists only the newest
per station (by list stamp; the others count as ``superseded_lists``): ``parsed`` is the
:class:`~.compact_codec.ParsedList` of an object list, whose rows follow the previous lists' in
``columns``, None for other types, whose payloads stay in the envelopes; then the child's
security counters and up to one ``(reason, detail, address)`` per rejection reason since the
last answer.
"""

import fcntl
import json
import os
import pickle
import queue
import select
import socket
import struct
import subprocess
import sys
import threading
import time
from typing import Dict, List, Optional, Tuple

from v2x_perception.rsu.envelope import Reason, SecurityPolicy
from v2x_perception.rsu.security import TrustStore
from v2x_perception.rsu.transport import SecureLink, UdpEndpoint

_LENGTH = struct.Struct('<Q')
#: A dead child is started again after this long [s].
RESTART_DELAY_S = 1.0
_F_SETPIPE_SZ = 1031  # fcntl.F_SETPIPE_SZ (Python >= 3.10), spelled out for older ones
#: Pipe buffer asked for: a cycle's objects (~3 MB at 100 x 200) in few copies.
PIPE_BYTES = 1 << 20


class ReceiverProcess:
    """Runs the receive side of a link in a child process.

    :param endpoint: the bound socket (the parent keeps sending from it).
    :param trust_store: path the child loads the trust store from ('' = empty).
    :param policy: keyword arguments of :class:`~.envelope.SecurityPolicy` besides the store.
    :param max_bytes: largest datagram accepted.
    :param list_types: ``{msg_type: payload type hash}`` of the object-list types the child
        parses (V2XCompactObjectList payloads).
    """

    def __init__(self, endpoint: UdpEndpoint, trust_store: str, policy: Dict, max_bytes: int,
                 list_types: Dict[int, int]):
        self.endpoint = endpoint
        self.config = {'fd': endpoint.sock.fileno(), 'trust_store': trust_store,
                       'policy': dict(policy), 'max_bytes': max_bytes,
                       'list_types': {str(int(k)): int(v) for k, v in list_types.items()}}
        self.restarts = 0
        self.proc = None
        self.closed = False
        self._pending = 0  # requests not answered yet
        self._down_since = None  # monotonic time the child was found dead, None while up
        self._start()

    def _start(self):
        self._pending = 0
        package_root = os.path.dirname(os.path.dirname(os.path.dirname(
            os.path.abspath(__file__))))
        env = dict(os.environ)
        env['PYTHONPATH'] = os.pathsep.join(p for p in (package_root,
                                                        env.get('PYTHONPATH', '')) if p)
        self.proc = subprocess.Popen(
            [sys.executable, '-m', 'v2x_perception.rsu.receiver_process',
             json.dumps(self.config)], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
            pass_fds=(self.config['fd'],), env=env)
        try:
            fcntl.fcntl(self.proc.stdout.fileno(), _F_SETPIPE_SZ, PIPE_BYTES)
        except OSError:  # above /proc/sys/fs/pipe-max-size: the default buffer works too
            pass

    def request(self):
        """Ask for everything received up to now; the child builds the answer in the
        background (the RSU asks at the end of a cycle) and :meth:`collect` reads it."""
        try:
            self.proc.stdin.write(b'?')
            self.proc.stdin.flush()
            self._pending += 1
        except (OSError, ValueError):  # a dead child (collect() restarts it) or closed
            pass

    def collect(self, timeout_s: float = 5.0) -> List[Tuple[List, Dict, Dict[str, int], List]]:
        """Ask once more and return the answers to every request outstanding, oldest first:
        each ``(items, columns, counters, rejects)`` (see the module doc).

        :raises RuntimeError: if the child died or did not answer (it is restarted; the lists
            it held are lost), or after :meth:`close`.
        """
        if self.closed:
            raise RuntimeError('receiver process closed')
        if self._down_since is not None:
            # A child that cannot start (broken install) must not be respawned every cycle.
            if time.monotonic() - self._down_since < RESTART_DELAY_S:
                raise RuntimeError('receiver process down; restarting in %.1f s' % (
                    RESTART_DELAY_S - (time.monotonic() - self._down_since)))
            self._down_since = None
            self.restarts += 1
            self._start()
        try:
            self.proc.stdin.write(b'?')
            self.proc.stdin.flush()
            self._pending += 1
            answers = []
            while self._pending:
                ready, _, _ = select.select([self.proc.stdout.fileno()], [], [], timeout_s)
                if not ready:
                    raise RuntimeError('no answer within %.1f s' % timeout_s)
                answers.append(pickle.loads(self._frame()))
                self._pending -= 1
            return answers
        except (OSError, EOFError, ValueError, pickle.UnpicklingError, RuntimeError) as e:
            code = self.proc.poll()
            self._stop()
            self._down_since = time.monotonic()
            raise RuntimeError('receiver process %s (%s); restarting in %.1f s' % (
                'exited with %s' % code if code is not None else 'failed', e,
                RESTART_DELAY_S))

    def _frame(self) -> bytes:
        # os.read, not the buffered pipe: read-ahead would hide a next answer from select().
        fd = self.proc.stdout.fileno()

        def read(n):
            parts, got = [], 0
            while got < n:
                part = os.read(fd, min(n - got, PIPE_BYTES))
                if not part:
                    raise EOFError('receiver process closed its output')
                parts.append(part)
                got += len(part)
            return b''.join(parts)

        return read(_LENGTH.unpack(read(_LENGTH.size))[0])

    def close(self):
        """Stop the child for good (later calls of :meth:`collect` raise)."""
        self.closed = True
        self._stop()

    def _stop(self):
        if self.proc is None:
            return
        for pipe in (self.proc.stdin, self.proc.stdout):
            try:
                pipe.close()
            except OSError:
                pass
        try:
            self.proc.wait(timeout=2.0)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()


def serve(config: Dict, requests, answers):
    """The child: receive until ``requests`` closes, answer each request byte."""
    import numpy as np

    from v2x_perception.rsu import compact_codec

    store = TrustStore.load(config['trust_store']) if config['trust_store'] else TrustStore()
    policy = SecurityPolicy(store, **config['policy'])
    endpoint = UdpEndpoint.from_socket(socket.socket(fileno=config['fd']), config['max_bytes'])
    link = SecureLink(endpoint, 0, None, policy, config['max_bytes'])
    list_types = {int(k): v for k, v in config['list_types'].items()}
    # (station, type) -> (envelopes, addr, parsed, records) of the newest list
    held: Dict[Tuple[int, int], Tuple] = {}
    others: List[Tuple] = []
    rejects: Dict[str, Tuple[str, str, Tuple]] = {}
    superseded = 0

    def stamp(parsed):
        return parsed.head[0], parsed.head[1]  # (secs, nsecs) of the list

    def on_reject(reason: Reason, detail: str, addr):
        rejects[reason.value] = (reason.value, detail, addr)

    def take(envelopes, addr):
        parsed = rec = None
        msg_type = int(envelopes[0].msg_type)
        if msg_type in list_types:
            try:
                if any(e.type_hash not in (0, list_types[msg_type]) for e in envelopes):
                    raise ValueError('message definition differs (type hash %08x, expected '
                                     '%08x)' % (envelopes[0].type_hash, list_types[msg_type]))
                parsed, rec = compact_codec.parse_lists([e.payload for e in envelopes])
            except ValueError as e:
                policy.count(Reason.BAD_PAYLOAD)
                on_reject(Reason.BAD_PAYLOAD, 'station %d: %s' % (envelopes[0].station_id, e),
                          addr)
                return
        for e in envelopes:  # checked; only the metadata travels on
            e.signed_bytes = e.signature = b''
            if parsed is not None:
                e.payload = b''
        return envelopes, addr, parsed, rec

    # Answers are written by a thread: while the parent is not reading, the pipe fills and the
    # write blocks, and receiving must go on meanwhile.
    outbox: 'queue.Queue[Optional[bytes]]' = queue.Queue()

    def write_answers():
        while True:
            data = outbox.get()
            if data is None:
                return
            answers.write(_LENGTH.pack(len(data)))
            answers.write(data)
            answers.flush()

    writer = threading.Thread(target=write_answers, name='answers', daemon=True)
    writer.start()
    while True:
        ready, _, _ = select.select([requests, endpoint.sock], [], [], 1.0)
        if endpoint.sock in ready:
            # A few datagrams at a time, so a request is answered within a few ms.
            for envelopes, addr in link.poll(0.0, on_reject, max_datagrams=16):
                item = take(envelopes, addr)
                if item is None:
                    continue
                # Of an object list only the newest per station matters to a cycle (the RSU
                # keeps one list per station): an older one is superseded and not handed over.
                key = (envelopes[0].station_id, int(envelopes[0].msg_type))
                kept = held.get(key)
                if item[2] is not None and kept is not None:
                    superseded += 1
                    if stamp(kept[2]) > stamp(item[2]):
                        continue
                    held[key] = item
                elif item[2] is not None:
                    held[key] = item
                else:  # other messages are handed over one by one
                    others.append(item)
        if requests in ready:
            asked = os.read(requests, 4096)
            if not asked:
                outbox.put(None)
                return
            items = others + list(held.values())
            held, others = {}, []
            counters = policy.snapshot()
            counters['incomplete_lists'] = link.assembler.incomplete
            counters['superseded_lists'] = superseded
            # One column pass over all lists' records (per list, numpy's call overhead would
            # cost more than the conversion).
            records = [item[3] for item in items if item[3] is not None]
            columns = compact_codec.record_columns(
                np.concatenate(records) if records else np.zeros(0, compact_codec.RECORD_DTYPE))
            data = pickle.dumps(([item[:3] for item in items], columns, counters,
                                 list(rejects.values())), protocol=pickle.HIGHEST_PROTOCOL)
            rejects = {}
            outbox.put(data)
            for _ in range(len(asked) - 1):  # several requests at once: empty answers
                outbox.put(pickle.dumps(([], {k: v[:0] for k, v in columns.items()}, counters,
                                         []), protocol=pickle.HIGHEST_PROTOCOL))


def main(argv: Optional[List[str]] = None):
    argv = sys.argv[1:] if argv is None else argv
    # The answer writer needs the interpreter lock back after every pipe write (1 MB): 0.5 ms
    # instead of the default 5 ms switch interval keeps a 4 MB answer from taking 15 ms.
    sys.setswitchinterval(0.0005)
    try:
        serve(json.loads(argv[0]), sys.stdin.fileno(), sys.stdout.buffer)
    except (BrokenPipeError, KeyboardInterrupt):
        pass


if __name__ == '__main__':
    main()
