"""Run stations each with its own ROS master on one machine (integration test and demo).

Vehicles and the RSU do not share a ROS master; this harness starts ``rosmaster --core -p PORT``
per station, sets parameters over the master's XML-RPC API, starts nodes as subprocesses with
their own ``ROS_MASTER_URI``, and reads JSON lines from probe nodes. Everything binds to
127.0.0.1. No rospy import here (the harness itself is not a ROS node).
"""

import json
import os
import queue
import signal
import socket
import subprocess
import threading
import time
import xmlrpc.client

# realpath: the workspace's package folder links back to the repository.
REPO = os.environ.get('V2X_REPO') or os.path.abspath(
    os.path.join(os.path.dirname(os.path.realpath(__file__)), '..', '..', '..'))
DEVEL_SETUP = os.path.join(REPO, 'build', 'ws', 'devel', 'setup.bash')
PYTHON = '/usr/bin/python3'


def free_port(kind=socket.SOCK_STREAM) -> int:
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def ros_environment(log_dir: str):
    """The environment of ``devel/setup.bash`` with /usr/bin first, logs under ``log_dir``."""
    if not os.path.exists(DEVEL_SETUP):
        raise RuntimeError('%s missing: run `make build` first' % DEVEL_SETUP)
    out = subprocess.run(['bash', '-c', 'export PATH=/usr/bin:/bin:$PATH; source "%s" && env -0'
                          % DEVEL_SETUP], check=True, stdout=subprocess.PIPE).stdout
    env = dict(kv.split('=', 1) for kv in out.decode().split('\0') if '=' in kv)
    env.update(ROS_IP='127.0.0.1', ROS_HOSTNAME='127.0.0.1', ROS_LOG_DIR=log_dir,
               ROS_HOME=log_dir, PYTHONUNBUFFERED='1')
    env.pop('ROS_MASTER_URI', None)
    return env


class Harness:
    """Owns every process it starts; :meth:`close` stops them (by pid, SIGINT then SIGKILL)."""

    def __init__(self, log_dir: str):
        self.log_dir = log_dir
        self.env = ros_environment(log_dir)
        self.procs = []
        self.lines = queue.Queue()

    def master(self, timeout_s: float = 15.0) -> str:
        port = free_port()
        uri = 'http://127.0.0.1:%d/' % port
        self._spawn(['rosmaster', '--core', '-p', str(port)], uri, 'master')
        proxy = xmlrpc.client.ServerProxy(uri)
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            try:
                proxy.getPid('/harness')
                return uri
            except OSError:
                time.sleep(0.1)
        raise RuntimeError('rosmaster on port %d did not come up' % port)

    @staticmethod
    def set_params(uri: str, namespace: str, params: dict):
        code, msg, _ = xmlrpc.client.ServerProxy(uri).setParam('/harness', namespace, params)
        if code != 1:
            raise RuntimeError('setParam %s: %s' % (namespace, msg))

    @staticmethod
    def get_param(uri: str, key: str):
        code, _, value = xmlrpc.client.ServerProxy(uri).getParam('/harness', key)
        return value if code == 1 else None

    def node(self, script: str, name: str, uri: str, params: dict = None, probe: str = None):
        """Start ``scripts/<script>`` as ``/<name>`` on master ``uri`` with private params."""
        if params:
            self.set_params(uri, '/' + name, params)
        cmd = [PYTHON, os.path.join(REPO, 'scripts', script), '__name:=' + name]
        return self._spawn(cmd, uri, name, probe)

    def roslaunch(self, name: str, uri: str, launch_file: str, args=()):
        """``roslaunch v2x_perception <launch_file> args`` on the running master ``uri`` (which
        master() started and waited for; ``--wait`` hangs in roslaunch 1.15's run_id lookup)."""
        cmd = ['roslaunch', 'v2x_perception', launch_file] + list(args)
        return self._spawn(cmd, uri, name)

    def probe(self, name: str, uri: str, topics):
        """A probe node printing one JSON line per message on ``topics`` [(topic, type)]."""
        cmd = [PYTHON, '-c', 'from v2x_perception.testing.probe_node import main; main()',
               '__name:=' + name] + ['%s=%s' % t for t in topics]
        return self._spawn(cmd, uri, name, probe=name)

    def _spawn(self, cmd, uri, name, probe=None):
        env = dict(self.env, ROS_MASTER_URI=uri)
        # One log per node and master: the stations' nodes share their names.
        port = uri.rstrip('/').rsplit(':', 1)[-1]
        log = open(os.path.join(self.log_dir, '%s@%s.log' % (name, port)), 'w')
        proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE if probe else log,
                                stderr=log, start_new_session=True)
        self.procs.append((proc, log))
        if probe:
            threading.Thread(target=self._read, args=(proc, probe), daemon=True).start()
        return proc

    def _read(self, proc, name):
        for line in proc.stdout:
            try:
                rec = json.loads(line)
            except ValueError:
                continue
            rec['probe'] = name
            self.lines.put(rec)

    def records(self, timeout_s: float):
        """Yield probe records until ``timeout_s`` passed (wall clock)."""
        deadline = time.monotonic() + timeout_s
        while True:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return
            try:
                yield self.lines.get(timeout=min(remaining, 0.2))
            except queue.Empty:
                continue

    def check_alive(self):
        for proc, log in self.procs:
            if proc.poll() is not None:
                raise RuntimeError('%s exited with %s (see %s)' % (proc.args, proc.returncode,
                                                                    log.name))

    def log_tails(self, lines: int = 4) -> str:
        """The last ``lines`` lines of every node's log, for a failing test's message."""
        out = []
        for proc, log in self.procs:
            log.flush()
            try:
                with open(log.name, errors='replace') as f:
                    tail = f.read().splitlines()[-lines:]
            except OSError:
                continue
            if tail:
                out.append('--- %s (%s)\n%s' % (os.path.basename(log.name), 'running' if
                                                  proc.poll() is None else 'exit %s' %
                                                  proc.returncode, '\n'.join(tail)))
        return '\n'.join(out)

    def close(self):
        # Nodes first, masters last (reverse start order); each by its own pid.
        for proc, _ in reversed(self.procs):
            if proc.poll() is None:
                try:
                    os.kill(proc.pid, signal.SIGINT)
                except OSError:
                    pass
        deadline = time.monotonic() + 5.0
        for proc, log in reversed(self.procs):
            try:
                proc.wait(timeout=max(deadline - time.monotonic(), 0.1))
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(timeout=2.0)
            log.close()
        self.procs = []
