"""The receive side and the signed sends of a :class:`~.transport.SecureLink` in a child process.

A Python thread cannot take the RSU's link load: every datagram needs the interpreter lock a few
times (select, recvfrom, hashing, signing or verifying), and while the fusion cycle runs it gets it
back only every switch interval (5 ms), so a hundred lists per cycle fall behind and the cycle
itself is slowed by the thread. The child process receives, authenticates, reassembles and checks
the object lists on the other core and hands them over when the parent asks (once per cycle), the
objects of all lists converted in one pass to one set of columns
(:func:`~.compact_codec.record_columns`) the parent only slices
(:func:`~.compact_codec.decode_columns`). It also signs and sends what the parent hands it, in
that order: all of the station's datagrams then come from one sequence counter, the child's (a
receiver's replay window would reject the numbers of a second counter).

Parent side: :class:`LinkProcess` (no rospy). Child: ``python3 -m
v2x_perception.link.link_process CONFIG`` with the bound socket inherited as a file descriptor,
or (MQTT, :mod:`.mqtt`) its own connection to the broker; the child exits when its stdin closes
(the parent ended).

Protocol. Messages are framed pickles (protocol 5, the arrays' memory out of band): the pickle's
length (uint64) and the number of buffers (uint32), the buffers' lengths (uint64 each), the pickle,
the buffers, all little-endian. Parent to child (stdin): ``b'?'`` asks for everything received;
``b'W'`` asks for the same, answered as soon as anything is received (at once if something is
held; a ``?`` that comes first answers it, then itself); ``b'S'`` and a framed send job,
``('send', msg_type, payloads, addr, destination_id, type_hash)``,
``('broadcast', msg_type, payload, addrs, type_hash)`` or the object lists of many receivers
(:meth:`LinkProcess.send_lists`), is encoded, signed and sent at once (the child reads its stdin
before its socket). Child to parent (stdout): each ``?`` is answered with a frame of ``(items,
columns, counters, rejects)``: ``items`` are the messages completed since the last answer as
``(envelopes, address, parsed)``, of the object lists only the newest per station (by list stamp;
the others count as ``superseded_lists``): ``parsed`` is the :class:`~.compact_codec.ParsedList` of
an object list, whose rows follow the previous lists' in ``columns``, None for other types, whose
payloads stay in the envelopes; then the child's counters (security checks, and the sends:
``sent_datagrams``, ``sent_bytes``, ``send_errors``, ``send_failures``, ``segmented_lists``) and up
to one ``(reason, detail, address)`` per rejection reason, one ``('send_failure', detail,
address)`` and one ``('receive_error', detail, address)`` (a received message whose handling
raised: counted in ``receive_errors``, the child goes on) since the last answer.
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

from v2x_perception.link.envelope import Reason, SecurityPolicy
from v2x_perception.link.security import Signer, TrustStore
from v2x_perception.link.transport import SecureLink, UdpEndpoint

_FRAME_HEAD = struct.Struct('<QI')  # pickle bytes, number of out-of-band buffers
#: A dead child is started again after this long [s].
RESTART_DELAY_S = 1.0
#: A child that takes no input for this long is taken for hung and killed [s].
WRITE_TIMEOUT_S = 2.0
#: The child serves the parent's commands before its socket for at most this long [s].
MAX_COMMANDS_FIRST_S = 0.05
_F_SETPIPE_SZ = 1031  # fcntl.F_SETPIPE_SZ (Python >= 3.10), spelled out for older ones
#: Pipe buffer asked for (each way): a cycle's objects (~3 MB at 100 x 200) in few copies.
PIPE_BYTES = 1 << 20


def _framed(obj) -> List:
    """``obj`` as the parts of one frame: lengths, pickle (protocol 5), its out-of-band
    buffers (the arrays' memory as it is, not copied into the pickle)."""
    buffers = []
    data = pickle.dumps(obj, protocol=5, buffer_callback=buffers.append)
    raws = [b.raw() for b in buffers]
    return [_FRAME_HEAD.pack(len(data), len(raws)) +
            struct.pack('<%dQ' % len(raws), *(r.nbytes for r in raws)), data] + raws


class LinkProcess:
    """Runs the receive side and the sends of a link in a child process.

    :param endpoint: the bound socket (shared with the child, which receives and sends on it),
        or None with ``mqtt``.
    :param trust_store: path the child loads the trust store from ('' = empty).
    :param policy: keyword arguments of :class:`~.envelope.SecurityPolicy` besides the store.
    :param max_bytes: largest datagram accepted or sent.
    :param list_types: ``{msg_type: payload type hash}`` of the object-list types the child
        parses (V2XCompactObjectList payloads).
    :param station_id: the envelope ``station_id`` of everything sent (0: receive only).
    :param private_key: PEM key the child signs with ('' = unsigned).
    :param mqtt: instead of the socket, the child's own broker connection:
        ``{'broker': BrokerConfig fields, 'subscriptions': [topic filters]}`` (:mod:`.mqtt`).
    """

    def __init__(self, endpoint: Optional[UdpEndpoint], trust_store: str, policy: Dict, max_bytes: int,
                 list_types: Dict[int, int], station_id: int = 0, private_key: str = '',
                 mqtt: Optional[Dict] = None):
        self.endpoint = endpoint
        self.config = {'fd': endpoint.sock.fileno() if mqtt is None else None, 'mqtt': mqtt,
                       'trust_store': trust_store,
                       'policy': dict(policy), 'max_bytes': max_bytes,
                       'list_types': {str(int(k)): int(v) for k, v in list_types.items()},
                       'station_id': int(station_id), 'private_key': private_key}
        self.restarts = 0
        self.proc = None
        self._max_future_ns = int(float(policy.get('max_future_s', 0.5)) * 1e9)
        self.closed = False
        self._pending = 0  # requests not answered yet
        self._down_since = None  # monotonic time the child was found dead, None while up
        self._write_lock = threading.Lock()  # whole commands, from any thread
        self._start()

    def _start(self):
        self._pending = 0
        # The child's replay windows start empty: it rejects what was stamped before it was
        # spawned (+ max_future_s), which its predecessor may have accepted.
        self.config['started_ns'] = time.time_ns()
        package_root = os.path.dirname(os.path.dirname(os.path.dirname(
            os.path.abspath(__file__))))
        env = dict(os.environ)
        env['PYTHONPATH'] = os.pathsep.join(p for p in (package_root,
                                                        env.get('PYTHONPATH', '')) if p)
        self.proc = subprocess.Popen(
            [sys.executable, '-m', 'v2x_perception.link.link_process',
             json.dumps(self.config)], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
            pass_fds=(self.config['fd'],) if self.config['fd'] is not None else (), env=env, bufsize=0)
        # Written without blocking: a child that stops reading must not stop the RSU's cycle.
        os.set_blocking(self.proc.stdin.fileno(), False)
        for pipe in (self.proc.stdin, self.proc.stdout):
            try:
                fcntl.fcntl(pipe.fileno(), _F_SETPIPE_SZ, PIPE_BYTES)
            except OSError:  # above /proc/sys/fs/pipe-max-size: the default buffer works too
                pass

    @property
    def accepts_from_ns(self) -> int:
        """The oldest timestamp the current child accepts [ns since the epoch]: the time it
        was spawned plus ``max_future_s`` (``before_start`` rejects)."""
        return self.config['started_ns'] + self._max_future_ns

    def _write(self, *parts: bytes) -> bool:
        with self._write_lock:
            proc = self.proc
            if self.closed or self._down_since is not None or proc is None:
                return False
            fd = proc.stdin.fileno() if not proc.stdin.closed else -1
            deadline = time.monotonic() + WRITE_TIMEOUT_S
            try:
                for part in parts:
                    view = memoryview(part)
                    while view:
                        try:
                            view = view[os.write(fd, view):]
                        except BlockingIOError:  # the pipe is full: the child is busy
                            remaining = deadline - time.monotonic()
                            if remaining <= 0:
                                raise TimeoutError('link process took no input for %.1f s'
                                                   % WRITE_TIMEOUT_S)
                            select.select([], [fd], [], remaining)
                return True
            except TimeoutError:  # hung: answers() restarts it
                self._down_since = time.monotonic()
                proc.kill()
                return False
            except (OSError, ValueError):  # a dead child (answers() restarts it) or closed
                return False

    def request(self):
        """Ask for everything received up to now; the child builds the answer in the
        background (the RSU asks at the end of a cycle) and :meth:`collect` reads it."""
        if self._write(b'?'):
            self._pending += 1

    def request_arrival(self):
        """Ask for everything received, answered when the first message arrives: then
        :meth:`answer_ready` returns True (and :meth:`collect` reads it with the rest)."""
        if self._write(b'W'):
            self._pending += 1

    def answer_ready(self, timeout_s: float) -> bool:
        """Wait up to ``timeout_s`` for an answer to be readable; False on timeout, or at once
        when nothing is asked (the child down)."""
        proc = self.proc
        if not self._pending or proc is None or proc.stdout.closed:
            time.sleep(max(0.0, timeout_s))
            return False
        try:
            return bool(select.select([proc.stdout.fileno()], [], [], max(0.0, timeout_s))[0])
        except (OSError, ValueError):  # closed meanwhile
            time.sleep(max(0.0, timeout_s))
            return False

    def send(self, msg_type: int, payloads: List[bytes], addr, destination_id: int = 0,
             type_hash: int = 0) -> bool:
        """Hand the segments of one message to the child, which signs and sends them
        (:meth:`.SecureLink.send`); False if the child is down. Failures in the child are
        counted in its counters (``send_errors``, ``send_failures``)."""
        return self._job(('send', int(msg_type), list(payloads), tuple(addr),
                          int(destination_id), int(type_hash)))

    def broadcast(self, msg_type: int, payload: bytes, addrs, type_hash: int = 0) -> bool:
        """Hand one message to the child, which sends it as one signed datagram to every
        address (:meth:`.SecureLink.broadcast`); False if the child is down."""
        return self._job(('broadcast', int(msg_type), payload, [tuple(a) for a in addrs],
                          int(type_hash)))

    def send_lists(self, msg_type: int, head: bytes, records, sources, max_payload_bytes: int,
                   receivers, type_hash: int = 0) -> bool:
        """Hand over the object lists of several receivers in one job: receiver ``(addr,
        destination_id, (a, b))`` gets ``records[a:b]`` with their ``sources`` after ``head``,
        segmented to ``max_payload_bytes`` (:func:`~.compact_codec.encode_segments`); the child
        encodes, signs and sends them. False if the child is down."""
        return self._job(('lists', int(msg_type), head, records, sources, int(max_payload_bytes),
                          [(tuple(addr), int(dest), (int(a), int(b)))
                           for addr, dest, (a, b) in receivers], int(type_hash)))

    def _job(self, job) -> bool:
        return self._write(b'S', *_framed(job))  # a cycle's records (~3 MB) not copied

    def collect(self, timeout_s: float = 5.0) -> List[Tuple[List, Dict, Dict[str, int], List]]:
        """Ask once more and return the answers to every request outstanding, oldest first:
        each ``(items, columns, counters, rejects)`` (see the module doc).

        :raises RuntimeError: if the child died or did not answer (it is restarted; the lists
            it held are lost), or after :meth:`close`.
        """
        return list(self.answers(timeout_s))

    def answers(self, timeout_s: float = 5.0):
        """:meth:`collect` as a generator: each answer is yielded as soon as it is read, so the
        caller takes over the older ones while the child still builds the newest."""
        if self.closed:
            raise RuntimeError('link process closed')
        if self._down_since is not None:
            # A child that cannot start (broken install) must not be respawned every cycle.
            if time.monotonic() - self._down_since < RESTART_DELAY_S:
                raise RuntimeError('link process down; restarting in %.1f s' % (
                    RESTART_DELAY_S - (time.monotonic() - self._down_since)))
            with self._write_lock:
                self._down_since = None
                self.restarts += 1
                self._start()
        try:
            if not self._write(b'?'):
                raise OSError('cannot write to the link process')
            self._pending += 1
            while self._pending:
                ready, _, _ = select.select([self.proc.stdout.fileno()], [], [], timeout_s)
                if not ready:
                    raise RuntimeError('no answer within %.1f s' % timeout_s)
                answer = self._answer()
                self._pending -= 1
                yield answer
        except (OSError, EOFError, ValueError, pickle.UnpicklingError, RuntimeError) as e:
            code = self.proc.poll()
            self._down_since = time.monotonic()  # sends fail from now on
            self._stop(kill=True)
            raise RuntimeError('link process %s (%s); restarting in %.1f s' % (
                'exited with %s' % code if code is not None else 'failed', e,
                RESTART_DELAY_S))

    def _answer(self):
        """Read one answer: the pickle and its out-of-band buffers, each straight into its own
        bytearray (the arrays of the answer are made on them, not copied again)."""
        # os.read, not the buffered pipe: read-ahead would hide a next answer from select().
        fd = self.proc.stdout.fileno()

        def read(n):
            buf = bytearray(n)
            view, got = memoryview(buf), 0
            while got < n:
                part = os.readv(fd, [view[got:got + PIPE_BYTES]])
                if not part:
                    raise EOFError('link process closed its output')
                got += part
            return buf

        head_bytes, count = _FRAME_HEAD.unpack(read(_FRAME_HEAD.size))
        sizes = struct.unpack('<%dQ' % count, read(8 * count)) if count else ()
        head = read(head_bytes)
        return pickle.loads(head, buffers=[read(n) for n in sizes])

    def close(self):
        """Stop the child for good (later calls of :meth:`collect` raise, sends fail)."""
        self.closed = True
        self._stop()

    def _stop(self, kill: bool = False):
        """End the child: at once (``kill``, it failed), or by closing its stdin."""
        if self.proc is None:
            return
        if kill:
            self.proc.kill()  # a write blocked on it fails now and releases the lock
        with self._write_lock:  # no write may reach the fd number once it is closed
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


class LinkServer:
    """The child: receives and verifies datagrams, holds the newest list per station, answers the
    parent's ``?`` and ``W`` and runs its send jobs (``S``), until the request pipe closes."""

    def __init__(self, config: Dict, requests, answers):
        from v2x_perception.link import compact_codec

        self.codec = compact_codec
        store = TrustStore.load(config['trust_store']) if config['trust_store'] else TrustStore()
        # Started when the parent spawned this child, not when it got here: datagrams stamped in
        # between wait in the socket and are new (see envelope's module doc on restarts).
        self.policy = SecurityPolicy(store, started_ns=config.get('started_ns'), **config['policy'])
        if config.get('mqtt'):
            from v2x_perception.link.mqtt import BrokerConfig, MqttEndpoint

            self.endpoint = MqttEndpoint(BrokerConfig(**config['mqtt']['broker']),
                                         config['mqtt']['subscriptions'], config['max_bytes'])
        else:
            self.endpoint = UdpEndpoint.from_socket(socket.socket(fileno=config['fd']), config['max_bytes'])
        signer = Signer.from_file(config['private_key']) if config.get('private_key') else None
        self.link = SecureLink(self.endpoint, config.get('station_id', 0), signer, self.policy,
                               config['max_bytes'])
        self.list_types = {int(k): v for k, v in config['list_types'].items()}
        self.requests = requests
        # (station, type) -> (envelopes, addr, parsed, records) of the newest list
        self.held: Dict[Tuple[int, int], Tuple] = {}
        self.others: List[Tuple] = []
        self.rejects: Dict[str, Tuple[str, str, Tuple]] = {}
        self.superseded = 0
        self.arrival_asked = False  # a 'W' is not answered yet
        self.receive_errors = 0  # received lists whose handling raised (counted, the child goes on)
        self.send_failures = 0
        self.segmented = 0  # object lists sent in more than one datagram
        # Answers are written by a thread: while the parent is not reading, the pipe fills and
        # the write blocks, and receiving must go on meanwhile.
        self.outbox: 'queue.Queue[Optional[List]]' = queue.Queue()
        self.writer = threading.Thread(target=self._write_answers, args=(answers,), name='answers',
                                       daemon=True)
        self.writer.start()

    def _write_answers(self, answers):
        while True:
            parts = self.outbox.get()
            if parts is None:
                return
            for part in parts:
                answers.write(part)
            answers.flush()

    def _on_reject(self, reason: Reason, detail: str, addr):
        self.rejects[reason.value] = (reason.value, detail, addr)

    def _take(self, envelopes, addr):
        parsed = rec = None
        msg_type = int(envelopes[0].msg_type)
        if msg_type in self.list_types:
            try:
                if any(e.type_hash not in (0, self.list_types[msg_type]) for e in envelopes):
                    raise ValueError('message definition differs (type hash %08x, expected '
                                     '%08x)' % (envelopes[0].type_hash, self.list_types[msg_type]))
                parsed, rec = self.codec.parse_lists([e.payload for e in envelopes])
            except ValueError as e:
                self.policy.count(Reason.BAD_PAYLOAD)
                self._on_reject(Reason.BAD_PAYLOAD, 'station %d: %s' % (envelopes[0].station_id, e), addr)
                return None
        for e in envelopes:  # checked; only the metadata travels on
            e.signed_bytes = e.signature = b''
            if parsed is not None:
                e.payload = b''
        return envelopes, addr, parsed, rec

    def _answer(self):
        import numpy as np

        items = self.others + list(self.held.values())
        self.held, self.others = {}, []
        link = self.link
        counters = self.policy.snapshot()
        counters.update(incomplete_lists=link.assembler.incomplete,
                        expired_lists=link.assembler.expired,
                        over_budget_lists=link.assembler.over_budget,
                        receive_errors=link.receive_errors + self.receive_errors,
                        superseded_lists=self.superseded,
                        sent_datagrams=link.sent_datagrams, sent_bytes=link.sent_bytes,
                        send_errors=link.send_errors, send_failures=self.send_failures,
                        segmented_lists=self.segmented)
        if hasattr(self.endpoint, 'snapshot'):  # the broker connection's
            counters.update(self.endpoint.snapshot())
        # One column pass over all lists' records (per list, numpy's call overhead would cost
        # more than the conversion), joined as bytes: np.concatenate would promote the
        # structured dtypes pair by pair (~3 ms here).
        records = np.frombuffer(b''.join(item[3].data for item in items if item[3] is not None),
                                self.codec.RECORD_DTYPE)
        columns = self.codec.record_columns(records)
        self.outbox.put(_framed(([item[:3] for item in items], columns, counters,
                                 list(self.rejects.values()))))
        self.rejects = {}

    def _failed(self, e: Exception, addr):
        self.send_failures += 1
        self.rejects['send_failure'] = ('send_failure', '%s: %s' % (type(e).__name__, e), addr)

    def _run(self, job):
        kind, msg_type = job[:2]
        if kind == 'lists':
            _, _, head, records, sources, max_payload, receivers, type_hash = job
            for addr, destination, (a, b) in receivers:
                try:
                    payloads = self.codec.encode_segments(head, records, sources, max_payload, range(a, b))
                    self.segmented += len(payloads) > 1
                    self.link.send(msg_type, payloads, addr, destination, type_hash)
                except Exception as e:  # one list that cannot go must not stop the others
                    self._failed(e, addr)
            return
        try:
            if kind == 'send':
                _, _, payloads, addr, destination, type_hash = job
                self.link.send(msg_type, payloads, addr, destination, type_hash)
            else:
                _, _, payload, addrs, type_hash = job
                self.link.broadcast(msg_type, payload, addrs, type_hash)
        except Exception as e:  # a bad job (too large, no segments) must not end the link
            self._failed(e, job[3] if kind == 'send' else ('*', 0))

    def _handle(self, buf: bytearray) -> int:
        """Run the complete commands at the start of ``buf``; returns the bytes used."""
        pos = 0
        while pos < len(buf):
            if buf[pos] == ord('?'):
                if self.arrival_asked:
                    self.arrival_asked = False
                    self._answer()
                self._answer()
                pos += 1
            elif buf[pos] == ord('W'):
                if self.held or self.others or self.arrival_asked:
                    self._answer()
                else:
                    self.arrival_asked = True
                pos += 1
            elif buf[pos] == ord('S'):
                p = pos + 1 + _FRAME_HEAD.size
                if len(buf) < p:
                    break
                n, count = _FRAME_HEAD.unpack_from(buf, pos + 1)
                if len(buf) < p + 8 * count:
                    break
                sizes = struct.unpack_from('<%dQ' % count, buf, p)
                p += 8 * count
                if len(buf) < p + n + sum(sizes):
                    break
                with memoryview(buf) as view:  # released before buf is trimmed
                    buffers, q = [], p + n
                    for size in sizes:  # copied out: buf is trimmed after
                        buffers.append(bytearray(view[q:q + size]))
                        q += size
                    job = pickle.loads(view[p:p + n], buffers=buffers)
                self._run(job)
                pos = q
            else:
                raise ValueError('unknown command byte %r from the parent' % buf[pos])
        return pos

    def _receive(self):
        # A few datagrams at a time (~0.3 ms each), so a request is answered within ~1 ms.
        for envelopes, addr in self.link.poll(0.0, self._on_reject, max_datagrams=4):
            try:  # nothing a sender puts in a list may end the child
                item = self._take(envelopes, addr)
                if item is None:
                    continue
                # Of an object list only the newest per station matters to a cycle (the RSU
                # keeps one list per station): an older one is superseded and not handed over.
                key = (envelopes[0].station_id, int(envelopes[0].msg_type))
                kept = self.held.get(key)
                if item[2] is not None and kept is not None:
                    self.superseded += 1
                    if _list_stamp(kept[2]) > _list_stamp(item[2]):
                        continue
                    self.held[key] = item
                elif item[2] is not None:
                    self.held[key] = item
                else:  # other messages are handed over one by one
                    self.others.append(item)
            except Exception as e:
                self.receive_errors += 1
                self.rejects['receive_error'] = ('receive_error', '%s: %s' % (type(e).__name__, e), addr)
        if self.arrival_asked and (self.held or self.others):
            self.arrival_asked = False
            self._answer()

    def serve(self):
        commands = bytearray()
        polled = time.monotonic()
        while True:
            ready, _, _ = select.select([self.requests, self.endpoint], [], [], 1.0)
            # Commands first: the sends are part of the RSU's cycle, datagrams can wait in the
            # socket's buffer (4 MB) until the parent has handed over all of a cycle's sends; but
            # never for longer than MAX_COMMANDS_FIRST_S, whatever the parent sends.
            if self.requests in ready:
                chunk = os.read(self.requests, PIPE_BYTES)
                if not chunk:
                    self.outbox.put(None)
                    self.endpoint.close()
                    return
                commands += chunk
                del commands[:self._handle(commands)]
            if self.endpoint in ready and (self.requests not in ready or
                                                time.monotonic() - polled > MAX_COMMANDS_FIRST_S):
                polled = time.monotonic()
                self._receive()


def _list_stamp(parsed):
    return parsed.head[0], parsed.head[1]  # (secs, nsecs) of the list


def serve(config: Dict, requests, answers):
    """The child's entry point: :class:`LinkServer` until ``requests`` closes."""
    LinkServer(config, requests, answers).serve()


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
