"""``v2x_keygen``: create ECDSA P-256 station keys for the OBU<->RSU link.

Example::

    v2x_keygen --dir /tmp/v2x_keys 1000 1 2 3 --trust-yaml /tmp/v2x_keys/trust.yaml

writes ``station_<id>.key.pem`` (private, mode 0600; give each one only to its station) and
``station_<id>.pub.pem`` (public; the trust store of the receivers) for every id, plus an
optional YAML trust-store map ``station_id: station_<id>.pub.pem``. A directory holding the
public keys is itself a valid trust store (private keys in it are ignored).
"""

import argparse
import os
import sys

from v2x_perception.link import security


def main(argv=None):
    ap = argparse.ArgumentParser(prog='v2x_keygen', description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('station_ids', nargs='+', type=int, help='station ids (1 .. 2^32-1)')
    ap.add_argument('-d', '--dir', required=True, help='output directory (created if missing)')
    ap.add_argument('--force', action='store_true', help='overwrite existing keys')
    ap.add_argument('--trust-yaml', help='also write a YAML trust store (station_id: pub PEM)')
    args = ap.parse_args(argv)
    for sid in args.station_ids:
        if not 0 < sid < 2 ** 32:
            ap.error('station id %d out of range' % sid)
    for sid in args.station_ids:
        try:
            priv, pub = security.generate_station_key(args.dir, sid, overwrite=args.force)
        except FileExistsError as e:
            print('v2x_keygen: %s exists (use --force to replace it)' % e, file=sys.stderr)
            return 1
        print('station %d: %s (private) %s (public)' % (sid, priv, pub))
    if args.trust_yaml:
        base = os.path.dirname(os.path.abspath(args.trust_yaml))
        with open(args.trust_yaml, 'w') as f:
            f.write('# Trust store: station_id -> public key PEM (relative to this file).\n')
            for sid in args.station_ids:
                path = os.path.relpath(security.public_key_path(os.path.abspath(args.dir), sid),
                                       base)
                f.write('%d: %s\n' % (sid, path))
        print('trust store: %s' % args.trust_yaml)
    return 0
