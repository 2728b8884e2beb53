"""Versioned, signed wire format of the OBU<->RSU link and the receive-side security checks.

Wire format, version 2 (all integers big-endian / network order)::

    offset size  field
    0      4     magic           b"V2XL"
    4      1     version         2 (1: object lists were V2XObjectList)
    5      1     msg_type        MsgType (1 object list up, 2 object list down, 3 advisory,
                                 4 signal state)
    6      1     segment         index of this segment, 0 .. segment_count-1
    7      1     segment_count   >= 1 (a list too big for one datagram is split into segments)
    8      4     station_id      sender (ETSI StationID)
    12     4     destination_id  receiving station, 0 = any
    16     8     sequence        per-sender counter, strictly increasing over all its datagrams
    24     8     timestamp_ns    sender time of sending [ns since the Unix epoch]
    32     4     type_hash       first 4 bytes of the payload's ROS md5sum (0 = not checked)
    36     4     payload_length  N
    40     N     payload         ROS 1 message serialization (type per msg_type)
    40+N   1     sig_alg         0 = unsigned, 1 = ECDSA P-256 with SHA-256
    41+N   64    signature       raw r || s over bytes [0, 41+N) (only if sig_alg = 1)

The signature covers the whole header, the payload and the algorithm byte, so no field can be
changed, and a signature cannot be stripped, without detection. The envelope is independent of
ROS: the payload is opaque bytes here.

Receive-side checks (:class:`SecurityPolicy`), in order, each failure counted by its
:class:`Reason`: size (oversized), framing (garbage, truncated, wrong_version, malformed,
unknown_type), unsigned, unknown_station, wrong_destination, stale (timestamp outside
``[now - max_age, now + max_future]``), before_start (timestamp before the receiver's start plus
``max_future``, see below), replayed (sequence seen, or older than the window), forged. The cheap
checks come first, so a replayed, stale or misaddressed datagram costs no signature verification;
the replay window is tested before the signature and updated only after a valid one (RFC 4303
section 3.4.3), so forged datagrams cannot poison a station's window.

Restarts. The replay windows live in memory: a restarted receiver has none. So that it does not
accept once more what its previous instance accepted, a receiver rejects every timestamp before
``started_ns + max_future`` (``before_start``). The previous instance ended before this one
started and accepted no timestamp later than its own clock plus ``max_future``, so nothing it
accepted can pass; an allowance the other way (start minus a skew) would reopen exactly that
window. The price: in the first ``max_future`` after a start (0.5 s by default) a sender loses its
datagrams, all of them if its clock equals the receiver's, fewer the further its clock leads.
"""

import dataclasses
import enum
import struct
import threading
import time
from collections import OrderedDict
from typing import Dict, Optional, Tuple

from v2x_perception.link.security import SIGNATURE_BYTES, Signer, TrustStore, verify_signature

MAGIC = b'V2XL'
VERSION = 2
HEADER = struct.Struct('>4sBBBBIIQqII')
HEADER_BYTES = HEADER.size  # 40
SIG_ALG_NONE = 0
SIG_ALG_ECDSA_P256_SHA256 = 1
#: Bytes an envelope adds to its payload when signed.
OVERHEAD_BYTES = HEADER_BYTES + 1 + SIGNATURE_BYTES
#: Largest UDP payload over IPv4.
UDP_MAX_BYTES = 65507


class MsgType(enum.IntEnum):
    """What the payload is (the ROS type is fixed per value)."""

    OBJECT_LIST_UP = 1  #: v2x_perception/V2XCompactObjectList, OBU -> RSU, global frame
    OBJECT_LIST_DOWN = 2  #: v2x_perception/V2XCompactObjectList, RSU -> OBU, vehicle frame
    ADVISORY = 3  #: v2x_perception/Advisory, RSU -> OBU
    SIGNAL_STATE = 4  #: v2x_perception/SignalState, RSU -> OBU


class Reason(str, enum.Enum):
    """Outcome of receiving a datagram; every value is a diagnostics counter."""

    ACCEPTED = 'accepted'
    OVERSIZED = 'oversized'
    GARBAGE = 'garbage'
    TRUNCATED = 'truncated'
    WRONG_VERSION = 'wrong_version'
    MALFORMED = 'malformed'
    UNKNOWN_TYPE = 'unknown_type'
    UNSIGNED = 'unsigned'
    UNKNOWN_STATION = 'unknown_station'
    FORGED = 'forged'
    WRONG_DESTINATION = 'wrong_destination'
    STALE = 'stale'
    BEFORE_START = 'before_start'  #: stamped before the receiver started (+ max_future)
    REPLAYED = 'replayed'
    BAD_PAYLOAD = 'bad_payload'  #: set by the ROS layer (type hash or deserialisation)
    #: dropped unverified: its source address spent its budget of failed verifications
    VERIFY_BUDGET = 'verify_budget'


class EnvelopeError(Exception):
    """A datagram that cannot be parsed; ``reason`` says why."""

    def __init__(self, reason: Reason, detail: str = ''):
        super().__init__('%s%s' % (reason.value, ': ' + detail if detail else ''))
        self.reason = reason
        self.detail = detail


@dataclasses.dataclass
class Envelope:
    """One datagram; :func:`decode` fills ``signed_bytes`` (the bytes the signature covers)."""

    msg_type: int
    station_id: int
    sequence: int
    timestamp_ns: int
    payload: bytes
    destination_id: int = 0
    segment: int = 0
    segment_count: int = 1
    type_hash: int = 0
    version: int = VERSION
    sig_alg: int = SIG_ALG_NONE
    signature: bytes = b''
    signed_bytes: bytes = b''


def encode(env: Envelope, signer: Optional[Signer] = None, max_bytes: int = UDP_MAX_BYTES) -> bytes:
    """Serialise (and sign, if ``signer`` is given) an envelope.

    :raises ValueError: if a field is out of range or the result exceeds ``max_bytes``.
    """
    if not 0 <= env.segment < env.segment_count <= 255:
        raise ValueError('segment %d of %d' % (env.segment, env.segment_count))
    head = HEADER.pack(MAGIC, env.version, int(env.msg_type), env.segment, env.segment_count,
                       env.station_id, env.destination_id, env.sequence, env.timestamp_ns,
                       env.type_hash, len(env.payload))
    alg = SIG_ALG_ECDSA_P256_SHA256 if signer is not None else SIG_ALG_NONE
    body = head + env.payload + bytes((alg,))
    data = body + signer.sign(body) if signer is not None else body
    if len(data) > max_bytes:
        raise ValueError('envelope of %d bytes exceeds %d' % (len(data), max_bytes))
    return data


def decode(data: bytes, max_bytes: int = UDP_MAX_BYTES) -> Envelope:
    """Parse a datagram; never raises anything but :class:`EnvelopeError`."""
    if len(data) > max_bytes:
        raise EnvelopeError(Reason.OVERSIZED, '%d > %d bytes' % (len(data), max_bytes))
    if len(data) < len(MAGIC) or data[:4] != MAGIC:
        raise EnvelopeError(Reason.GARBAGE, 'bad magic')
    if len(data) < 5:
        raise EnvelopeError(Reason.TRUNCATED, 'no version')
    if data[4] != VERSION:
        raise EnvelopeError(Reason.WRONG_VERSION, 'version %d, expected %d' % (data[4], VERSION))
    if len(data) < HEADER_BYTES + 1:
        raise EnvelopeError(Reason.TRUNCATED, '%d bytes, header needs %d' % (len(data),
                                                                           HEADER_BYTES + 1))
    (_, version, msg_type, segment, segment_count, station_id, destination_id, sequence,
     timestamp_ns, type_hash, length) = HEADER.unpack_from(data)
    end = HEADER_BYTES + length
    if end + 1 > len(data):
        raise EnvelopeError(Reason.TRUNCATED, 'payload of %d bytes, %d present' % (
            length, len(data) - HEADER_BYTES))
    sig_alg = data[end]
    if sig_alg == SIG_ALG_NONE:
        sig_len = 0
    elif sig_alg == SIG_ALG_ECDSA_P256_SHA256:
        sig_len = SIGNATURE_BYTES
    else:
        raise EnvelopeError(Reason.MALFORMED, 'signature algorithm %d' % sig_alg)
    if len(data) < end + 1 + sig_len:
        raise EnvelopeError(Reason.TRUNCATED, 'signature cut short')
    if len(data) > end + 1 + sig_len:
        raise EnvelopeError(Reason.MALFORMED, '%d trailing bytes' % (len(data) - end - 1 - sig_len))
    if segment_count == 0 or segment >= segment_count:
        raise EnvelopeError(Reason.MALFORMED, 'segment %d of %d' % (segment, segment_count))
    if msg_type not in MsgType._value2member_map_:
        raise EnvelopeError(Reason.UNKNOWN_TYPE, 'message type %d' % msg_type)
    return Envelope(msg_type=MsgType(msg_type), station_id=station_id, sequence=sequence,
                    timestamp_ns=timestamp_ns, payload=bytes(data[HEADER_BYTES:end]),
                    destination_id=destination_id, segment=segment, segment_count=segment_count,
                    type_hash=type_hash, version=version, sig_alg=sig_alg,
                    signature=bytes(data[end + 1:]), signed_bytes=bytes(data[:end + 1]))


class ReplayWindow:
    """Sliding anti-replay window of one sender (as IPsec ESP, RFC 4303 section 3.4.3).

    Accepts a sequence number once, tolerates reordering within ``size`` numbers, rejects
    anything older than the window.
    """

    def __init__(self, size: int = 64):
        if size < 1:
            raise ValueError('window size must be >= 1')
        self.size = size
        self.highest = None
        self._mask = 0  # bit k set: highest - k was seen

    def check(self, sequence: int) -> bool:
        """True if ``sequence`` is new (does not record it)."""
        if self.highest is None or sequence > self.highest:
            return True
        offset = self.highest - sequence
        return offset < self.size and not (self._mask >> offset) & 1

    def record(self, sequence: int):
        if self.highest is None:
            self.highest, self._mask = sequence, 1
        elif sequence > self.highest:
            shift = sequence - self.highest
            self._mask = ((self._mask << shift) | 1) & ((1 << self.size) - 1) if shift < self.size \
                else 1
            self.highest = sequence
        else:
            self._mask |= 1 << (self.highest - sequence)


class SecurityPolicy:
    """Authenticates decoded envelopes and counts every outcome by :class:`Reason`.

    :param trust_store: public keys of the stations to accept.
    :param own_station_id: datagrams addressed to another station are rejected (0: accept any).
    :param require_signature: reject unsigned datagrams (only switch off for debugging).
    :param max_age_s: oldest accepted timestamp relative to the receiver's clock [s].
    :param max_future_s: how far a timestamp may be ahead of the receiver's clock [s].
    :param replay_window: sequence numbers of reordering tolerated per station.
    :param started_ns: when this receiver started [ns since the epoch, receiver clock]; None:
        now. Timestamps before ``started_ns + max_future_s`` are rejected as ``before_start``
        (see the module doc): pass the start of the receiving process, not a later time.
    :param max_unsigned_windows: replay windows kept for stations that sent unsigned datagrams
        (``require_signature`` false: any id can come in); the least recently used one beyond
        this is dropped and counted (``evicted_windows``). Signed stations have a window only
        once authenticated, at most one per trusted key, and are never evicted.
    """

    def __init__(self, trust_store: TrustStore, own_station_id: int = 0,
                 require_signature: bool = True, max_age_s: float = 2.0,
                 max_future_s: float = 0.5, replay_window: int = 256,
                 started_ns: Optional[int] = None, max_unsigned_windows: int = 1024):
        self.trust_store = trust_store
        self.own_station_id = own_station_id
        self.require_signature = require_signature
        self.max_age_ns = int(max_age_s * 1e9)
        self.max_future_ns = int(max_future_s * 1e9)
        self.replay_window = replay_window
        self.started_ns = time.time_ns() if started_ns is None else int(started_ns)
        #: The oldest timestamp accepted [ns since the epoch].
        self.accepts_from_ns = self.started_ns + self.max_future_ns
        self.max_unsigned_windows = max(1, int(max_unsigned_windows))
        self._windows: Dict[int, ReplayWindow] = {}
        self._unsigned_windows: 'OrderedDict[int, ReplayWindow]' = OrderedDict()
        self._lock = threading.Lock()
        self.counters: Dict[str, int] = {r.value: 0 for r in Reason}
        self.counters['evicted_windows'] = 0

    def count(self, reason: Reason):
        with self._lock:
            self.counters[reason.value] += 1

    def check(self, env: Envelope, now_ns: int) -> Reason:
        """Authenticate ``env`` (from :func:`decode`); returns and counts the outcome."""
        reason = self._check(env, now_ns)
        self.count(reason)
        return reason

    def _check(self, env: Envelope, now_ns: int) -> Reason:
        signed = env.sig_alg != SIG_ALG_NONE
        key = None
        if not signed:
            if self.require_signature:
                return Reason.UNSIGNED
        else:
            key = self.trust_store.get(env.station_id)
            if key is None:
                return Reason.UNKNOWN_STATION
        # The cheap checks before the signature (a replay costs no verification).
        if self.own_station_id and env.destination_id not in (0, self.own_station_id):
            return Reason.WRONG_DESTINATION
        age = now_ns - env.timestamp_ns
        if age > self.max_age_ns or -age > self.max_future_ns:
            return Reason.STALE
        if env.timestamp_ns < self.accepts_from_ns:
            return Reason.BEFORE_START
        windows = self._windows if signed else self._unsigned_windows
        with self._lock:
            window = windows.get(env.station_id)
            if window is not None and not window.check(env.sequence):
                return Reason.REPLAYED
        if signed and not verify_signature(key, env.signed_bytes, env.signature):
            return Reason.FORGED
        with self._lock:  # tested again: another thread may have taken the number meanwhile
            window = windows.get(env.station_id)
            if window is None:
                window = windows[env.station_id] = ReplayWindow(self.replay_window)
                if not signed and len(windows) > self.max_unsigned_windows:
                    windows.popitem(last=False)
                    self.counters['evicted_windows'] += 1
            elif not window.check(env.sequence):
                return Reason.REPLAYED
            if not signed:
                windows.move_to_end(env.station_id)
            window.record(env.sequence)
        return Reason.ACCEPTED

    def receive(self, data: bytes, now_ns: int, max_bytes: int = UDP_MAX_BYTES
                ) -> Tuple[Reason, Optional[Envelope], str]:
        """Decode and authenticate one datagram: (reason, envelope if accepted, detail)."""
        try:
            env = decode(data, max_bytes)
        except EnvelopeError as e:
            self.count(e.reason)
            return e.reason, None, e.detail
        reason = self.check(env, now_ns)
        return reason, (env if reason == Reason.ACCEPTED else None), ''

    def snapshot(self) -> Dict[str, int]:
        with self._lock:
            return dict(self.counters)
