"""The receive side of a :class:`~.transport.SecureLink` in a child process.

A Python thread cannot take the RSU's receive load: every datagram needs the interpreter lock
a few times (select, recvfrom, hashing, verification), and while the fusion cycle runs it gets
it back only every switch interval (5 ms), so a hundred lists per cycle fall behind. The child
process receives, authenticates, reassembles and checks the object lists on the other core and
hands them over when the parent asks (once per cycle), the records of all lists as one block
the parent converts in one pass (:func:`~.compact_codec.decode_parsed`).

Parent side: :class:`ReceiverProcess` (no rospy). Child: ``python3 -m
v2x_perception.rsu.receiver_process CONFIG`` with the bound socket inherited as a file
descriptor; the child exits when its stdin closes (the parent ended).

Protocol: the parent writes one byte to the child's stdin to ask; the child answers on stdout
with two frames (8-byte little-endian length, then the bytes): a pickle of ``(items, counters,
rejects)`` and the records. ``items`` are the messages completed since the last answer as
``(envelopes, address, parsed)`` (``parsed``: the :class:`~.compact_codec.ParsedList` of an
object list, whose records follow the previous lists' in the records frame; None for other
types, whose payloads stay in the envelopes), then the child's security counters and up to
one ``(reason, detail, address)`` per rejection reason since the last answer.
"""

import fcntl
import json
import os
import pickle
import select
import socket
import struct
import subprocess
import sys
from typing import Dict, List, Optional, Tuple

from v2x_perception.rsu.envelope import Reason, SecurityPolicy
from v2x_perception.rsu.security import TrustStore
from v2x_perception.rsu.transport import SecureLink, UdpEndpoint

_LENGTH = struct.Struct('<Q')
_F_SETPIPE_SZ = 1031  # fcntl.F_SETPIPE_SZ (Python >= 3.10), spelled out for older ones
#: Pipe buffer asked for: a cycle's records (~3 MB at 100 x 200) in few copies.
PIPE_BYTES = 1 << 20
#: Lists held per station between two requests; older ones are dropped (and counted).
MAX_HELD_PER_STATION = 8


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
        self._start()

    def _start(self):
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

    def collect(self, timeout_s: float = 5.0) -> Tuple[List, bytes, Dict[str, int], List]:
        """Everything received since the last call: (items, records, counters, rejects).

        :raises RuntimeError: if the child died or did not answer (it is restarted; the lists
            it held are lost).
        """
        try:
            self.proc.stdin.write(b'?')
            self.proc.stdin.flush()
            ready, _, _ = select.select([self.proc.stdout.fileno()], [], [], timeout_s)
            if not ready:
                raise RuntimeError('no answer within %.1f s' % timeout_s)
            items, counters, rejects = pickle.loads(self._frame())
            return items, self._frame(), counters, rejects
        except (OSError, EOFError, ValueError, pickle.UnpicklingError, RuntimeError) as e:
            code = self.proc.poll()
            self.close()
            self.restarts += 1
            self._start()
            raise RuntimeError('receiver process %s (%s); restarted' % (
                'exited with %s' % code if code is not None else 'failed', e))

    def _frame(self) -> bytes:
        head = self.proc.stdout.read(_LENGTH.size)
        n = _LENGTH.unpack(head)[0] if len(head) == _LENGTH.size else -1
        data = self.proc.stdout.read(n) if n >= 0 else b''
        if len(data) != n:
            raise EOFError('receiver process closed its output')
        return data

    def close(self):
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
    from v2x_perception.rsu import compact_codec

    store = TrustStore.load(config['trust_store']) if config['trust_store'] else TrustStore()
    policy = SecurityPolicy(store, **config['policy'])
    endpoint = UdpEndpoint.from_socket(socket.socket(fileno=config['fd']), config['max_bytes'])
    link = SecureLink(endpoint, 0, None, policy, config['max_bytes'])
    list_types = {int(k): v for k, v in config['list_types'].items()}
    held: Dict[int, List] = {}  # station -> [(envelopes, addr, parsed, record bytes)]
    rejects: Dict[str, Tuple[str, str, Tuple]] = {}
    dropped = 0

    def on_reject(reason: Reason, detail: str, addr):
        rejects[reason.value] = (reason.value, detail, addr)

    def take(envelopes, addr):
        parsed = records = None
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
            records = rec.tobytes()
        for e in envelopes:  # checked; only the metadata travels on
            e.signed_bytes = e.signature = b''
            if parsed is not None:
                e.payload = b''
        return envelopes, addr, parsed, records

    while True:
        ready, _, _ = select.select([requests, endpoint.sock], [], [], 1.0)
        if endpoint.sock in ready:
            # A few datagrams at a time, so a request is answered within a few ms.
            for envelopes, addr in link.poll(0.0, on_reject, max_datagrams=16):
                item = take(envelopes, addr)
                if item is None:
                    continue
                queue = held.setdefault(envelopes[0].station_id, [])
                queue.append(item)
                if len(queue) > MAX_HELD_PER_STATION:
                    del queue[0]
                    dropped += 1
        if requests in ready:
            if not os.read(requests, 4096):
                return
            items = [item for queue in held.values() for item in queue]
            held = {}
            counters = policy.snapshot()
            counters['incomplete_lists'] = link.assembler.incomplete
            counters['receiver_dropped_lists'] = dropped
            meta = pickle.dumps(([item[:3] for item in items], counters,
                                 list(rejects.values())), protocol=pickle.HIGHEST_PROTOCOL)
            records = [item[3] for item in items if item[3] is not None]
            rejects = {}
            answers.write(_LENGTH.pack(len(meta)))
            answers.write(meta)
            answers.write(_LENGTH.pack(sum(len(r) for r in records)))
            for r in records:
                answers.write(r)
            answers.flush()


def main(argv: Optional[List[str]] = None):
    argv = sys.argv[1:] if argv is None else argv
    try:
        serve(json.loads(argv[0]), sys.stdin.fileno(), sys.stdout.buffer)
    except (BrokenPipeError, KeyboardInterrupt):
        pass


if __name__ == '__main__':
    main()
