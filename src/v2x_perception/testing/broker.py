"""A real mosquitto broker for tests and benchmarks (issue 22): started on a free loopback port
with its own configuration file (optionally passwords or TLS), stopped and started again on the
same port (a broker restart). :func:`self_signed_tls` makes a CA and a server certificate for it.

:func:`mosquitto_path` is None where mosquitto is not installed: tests skip with a message then.
"""

import getpass
import os
import shutil
import socket
import subprocess
import time
from typing import Optional

from v2x_perception.testing.multimaster import free_port


def mosquitto_path() -> Optional[str]:
    return shutil.which('mosquitto', path='/usr/sbin:/usr/bin:/sbin:/bin')


class Mosquitto:
    """mosquitto on ``127.0.0.1:port`` (a free one by default), anonymous, no persistence.

    :param workdir: where its configuration and log go.
    :param password_file: a mosquitto_passwd file: anonymous clients are refused then.
    :param tls: ``(ca_file, cert_file, key_file)``: the listener speaks TLS only.
    """

    def __init__(self, workdir: str, port: int = 0, password_file: str = '', tls=None):
        self.path = mosquitto_path()
        if self.path is None:
            raise RuntimeError('mosquitto is not installed (apt install mosquitto)')
        os.makedirs(workdir, exist_ok=True)
        self.port = port or free_port(socket.SOCK_STREAM)
        self.conf = os.path.join(workdir, 'mosquitto.conf')
        self.log = os.path.join(workdir, 'mosquitto.log')
        with open(self.conf, 'w') as f:
            f.write('listener %d 127.0.0.1\n' % self.port)
            f.write('persistence false\n')
            # Started as root, mosquitto would become user "mosquitto" and could not read files
            # in the test's directory; as another user this has no effect.
            f.write('user %s\n' % getpass.getuser())
            f.write('max_queued_messages 100000\n')
            if tls:
                f.write('cafile %s\ncertfile %s\nkeyfile %s\n' % tuple(tls))
            if password_file:
                f.write('allow_anonymous false\npassword_file %s\n' % password_file)
            else:
                f.write('allow_anonymous true\n')
        self.proc = None
        self.start()

    def start(self, timeout_s: float = 10.0):
        """Start it and wait until it accepts connections."""
        log = open(self.log, 'a')
        self.proc = subprocess.Popen([self.path, '-c', self.conf], stdout=log, stderr=subprocess.STDOUT)
        log.close()
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError('mosquitto exited with %s:\n%s' % (self.proc.returncode, self.log_tail()))
            try:  # (a TLS listener accepts the TCP connection too)
                socket.create_connection(('127.0.0.1', self.port), timeout=0.5).close()
                return
            except OSError:
                time.sleep(0.05)
        raise RuntimeError('mosquitto did not listen on %d within %.0f s' % (self.port, timeout_s))

    def stop(self):
        if self.proc is not None and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=5.0)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self.proc = None

    def log_tail(self, lines: int = 20) -> str:
        try:
            with open(self.log) as f:
                return ''.join(f.readlines()[-lines:])
        except OSError:
            return ''

    def close(self):
        self.stop()


def self_signed_tls(directory: str, host: str = '127.0.0.1'):
    """A CA and a server certificate for ``host`` signed by it (python3-cryptography), written to
    ``directory``: returns ``(ca_file, cert_file, key_file)``."""
    import datetime
    import ipaddress

    from cryptography import x509
    from cryptography.hazmat.primitives import hashes, serialization
    from cryptography.hazmat.primitives.asymmetric import ec
    from cryptography.x509.oid import NameOID

    os.makedirs(directory, exist_ok=True)
    now = datetime.datetime.now(datetime.timezone.utc)
    ca_key, key = ec.generate_private_key(ec.SECP256R1()), ec.generate_private_key(ec.SECP256R1())
    ca_name = x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, 'v2x test CA')])
    ca = (x509.CertificateBuilder().subject_name(ca_name).issuer_name(ca_name).public_key(ca_key.public_key())
          .serial_number(x509.random_serial_number()).not_valid_before(now - datetime.timedelta(hours=1))
          .not_valid_after(now + datetime.timedelta(days=1))
          .add_extension(x509.BasicConstraints(ca=True, path_length=None), critical=True)
          .sign(ca_key, hashes.SHA256()))
    cert = (x509.CertificateBuilder().subject_name(x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, host)]))
            .issuer_name(ca_name).public_key(key.public_key()).serial_number(x509.random_serial_number())
            .not_valid_before(now - datetime.timedelta(hours=1)).not_valid_after(now + datetime.timedelta(days=1))
            .add_extension(x509.SubjectAlternativeName([x509.IPAddress(ipaddress.ip_address(host))]), critical=False)
            .sign(ca_key, hashes.SHA256()))
    paths = [os.path.join(directory, n) for n in ('ca.pem', 'server.pem', 'server.key')]
    with open(paths[0], 'wb') as f:
        f.write(ca.public_bytes(serialization.Encoding.PEM))
    with open(paths[1], 'wb') as f:
        f.write(cert.public_bytes(serialization.Encoding.PEM))
    with open(paths[2], 'wb') as f:
        f.write(key.private_bytes(serialization.Encoding.PEM, serialization.PrivateFormat.TraditionalOpenSSL,
                                  serialization.NoEncryption()))
    return tuple(paths)
