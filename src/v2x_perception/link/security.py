"""Station keys and the trust store (ECDSA P-256 / SHA-256, as IEEE 1609.2 and ETSI TS 103 097).

Each station (OBU or RSU) signs every datagram with its private key; a receiver accepts only
stations whose public key is in its trust store. The trust store is either a directory of PEM
files named ``station_<id>.pub.pem`` (``<id>.pem`` also accepted) or a YAML map
``station_id: path/to/key.pub.pem`` (relative paths are relative to the YAML file).

Real deployments use certificates issued by a PKI (authorization tickets); a static trust store
is the pre-provisioned equivalent and keeps the verification path identical.
"""

import hashlib
import os
import re
from typing import Dict, Optional

from cryptography.exceptions import InvalidSignature
from cryptography.hazmat.primitives import hashes, serialization
from cryptography.hazmat.primitives.asymmetric import ec
from cryptography.hazmat.primitives.asymmetric.utils import (Prehashed, decode_dss_signature,
                                                             encode_dss_signature)

#: Raw signature size: r || s, 32 bytes each (the fixed-size form IEEE 1609.2 carries).
SIGNATURE_BYTES = 64

_PUB_NAME = re.compile(r'^(?:station_)?(\d+)(?:\.pub)?\.pem$')
#: ECDSA over a SHA-256 digest computed by hashlib (the same signature as hashing inside
#: cryptography, at half the cost per datagram: the RSU signs and verifies hundreds per cycle).
_ECDSA_SHA256 = ec.ECDSA(Prehashed(hashes.SHA256()))


def private_key_path(directory: str, station_id: int) -> str:
    return os.path.join(directory, 'station_%d.key.pem' % station_id)


def public_key_path(directory: str, station_id: int) -> str:
    return os.path.join(directory, 'station_%d.pub.pem' % station_id)


def generate_station_key(directory: str, station_id: int, overwrite: bool = False):
    """Create ``station_<id>.key.pem`` (mode 0600) and ``station_<id>.pub.pem`` in ``directory``.

    :returns: (private key path, public key path).
    :raises FileExistsError: if the private key exists and ``overwrite`` is false.
    """
    os.makedirs(directory, exist_ok=True)
    priv_path = private_key_path(directory, station_id)
    pub_path = public_key_path(directory, station_id)
    if os.path.exists(priv_path) and not overwrite:
        raise FileExistsError(priv_path)
    key = ec.generate_private_key(ec.SECP256R1())
    priv_pem = key.private_bytes(serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8,
                                 serialization.NoEncryption())
    # Create with 0600 from the start so the key is never world-readable, even briefly.
    fd = os.open(priv_path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    os.fchmod(fd, 0o600)  # O_CREAT's mode applies to new files only: an overwritten one keeps its own
    with os.fdopen(fd, 'wb') as f:
        f.write(priv_pem)
    with open(pub_path, 'wb') as f:
        f.write(key.public_key().public_bytes(serialization.Encoding.PEM,
                                              serialization.PublicFormat.SubjectPublicKeyInfo))
    return priv_path, pub_path


def load_private_key(path: str) -> ec.EllipticCurvePrivateKey:
    with open(path, 'rb') as f:
        key = serialization.load_pem_private_key(f.read(), password=None)
    if not isinstance(key, ec.EllipticCurvePrivateKey) or key.curve.name != 'secp256r1':
        raise ValueError('%s: not an ECDSA P-256 private key' % path)
    return key


def load_public_key(path: str) -> ec.EllipticCurvePublicKey:
    with open(path, 'rb') as f:
        key = serialization.load_pem_public_key(f.read())
    if not isinstance(key, ec.EllipticCurvePublicKey) or key.curve.name != 'secp256r1':
        raise ValueError('%s: not an ECDSA P-256 public key' % path)
    return key


class Signer:
    """Signs byte strings with a station's private key; signatures are raw 64-byte r || s."""

    def __init__(self, private_key: ec.EllipticCurvePrivateKey):
        self._key = private_key

    @classmethod
    def from_file(cls, path: str) -> 'Signer':
        return cls(load_private_key(path))

    def sign(self, data: bytes) -> bytes:
        r, s = decode_dss_signature(self._key.sign(hashlib.sha256(data).digest(), _ECDSA_SHA256))
        return r.to_bytes(32, 'big') + s.to_bytes(32, 'big')


def verify_signature(public_key: ec.EllipticCurvePublicKey, data: bytes, signature: bytes) -> bool:
    """True if ``signature`` (raw r || s) is a valid ECDSA P-256 / SHA-256 signature of ``data``."""
    if len(signature) != SIGNATURE_BYTES:
        return False
    r = int.from_bytes(signature[:32], 'big')
    s = int.from_bytes(signature[32:], 'big')
    if r == 0 or s == 0:
        return False
    try:
        public_key.verify(encode_dss_signature(r, s), hashlib.sha256(data).digest(), _ECDSA_SHA256)
        return True
    except (InvalidSignature, ValueError):
        return False


class TrustStore:
    """Public keys of the stations a receiver trusts, by station id."""

    def __init__(self, keys: Optional[Dict[int, ec.EllipticCurvePublicKey]] = None):
        self._keys = dict(keys or {})

    def __contains__(self, station_id: int) -> bool:
        return station_id in self._keys

    def __len__(self) -> int:
        return len(self._keys)

    def get(self, station_id: int) -> Optional[ec.EllipticCurvePublicKey]:
        return self._keys.get(station_id)

    def add(self, station_id: int, key: ec.EllipticCurvePublicKey):
        self._keys[int(station_id)] = key

    def station_ids(self):
        return sorted(self._keys)

    @classmethod
    def load(cls, path: str) -> 'TrustStore':
        """Load from a directory of ``station_<id>.pub.pem`` files or from a YAML map file."""
        if os.path.isdir(path):
            return cls.from_directory(path)
        return cls.from_yaml(path)

    @classmethod
    def from_directory(cls, directory: str) -> 'TrustStore':
        store = cls()
        for name in sorted(os.listdir(directory)):
            m = _PUB_NAME.match(name)
            # Private keys (station_<id>.key.pem) in the same directory are skipped by the regex.
            if m:
                store.add(int(m.group(1)), load_public_key(os.path.join(directory, name)))
        return store

    @classmethod
    def from_yaml(cls, yaml_path: str) -> 'TrustStore':
        import yaml

        with open(yaml_path) as f:
            mapping = yaml.safe_load(f) or {}
        if not isinstance(mapping, dict):
            raise ValueError('%s: expected a map station_id -> PEM path' % yaml_path)
        base = os.path.dirname(os.path.abspath(yaml_path))
        store = cls()
        for station_id, pem in mapping.items():
            pem_path = pem if os.path.isabs(pem) else os.path.join(base, pem)
            store.add(int(station_id), load_public_key(pem_path))
        return store
