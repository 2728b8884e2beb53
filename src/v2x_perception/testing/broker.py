"""A real mosquitto broker for tests and benchmarks (issue 22): started on a free loopback port
with its own configuration file, stopped and started again on the same port (a broker restart).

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
    """

    def __init__(self, workdir: str, port: int = 0, password_file: str = ''):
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
            try:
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
