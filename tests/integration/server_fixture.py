"""Starting and stopping a real `raystream serve` for integration tests."""
import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
import urllib.request

try:
    import raystream  # noqa: F401  the installed package (the test setup installs proto/python into build/pyenv)
except ImportError:  # run by hand with another interpreter: the package's source
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "proto", "python"))

BIN = os.environ.get("RAYSTREAM_BIN", "build/bin/raystream")
ROOT = os.environ.get("RAYSTREAM_ROOT", os.path.join(os.path.dirname(__file__), "..", ".."))


class RunningServer:
    """`raystream serve` on a free port with the given config (a dict), until stop()."""

    def __init__(self, config, extra_args=(), ssl_context=None):
        self.dir = tempfile.TemporaryDirectory(prefix="raystream-server-")
        config = dict(config)
        config.setdefault("port", 0)
        config.setdefault("scenes_dir", os.path.join(ROOT, "configs", "scenes"))
        config.setdefault("web_root", os.path.join(self.dir.name, "web"))
        self.config_path = os.path.join(self.dir.name, "server.json")
        with open(self.config_path, "w") as f:
            json.dump(config, f)
        self.proc = subprocess.Popen([BIN, "serve", "--config", self.config_path, *extra_args],
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        line = self.proc.stdout.readline()
        m = re.search(r"(https?)://[^:]+:(\d+)", line)
        if not m:
            err = self.proc.stderr.read()
            raise RuntimeError(f"server did not start: {line!r} {err}")
        self.port = int(m.group(2))
        tls = m.group(1) == "https"
        self.ssl = ssl_context  # for https:// requests of get()
        self.http = f"{'https' if tls else 'http'}://127.0.0.1:{self.port}"
        self.url = f"{'wss' if tls else 'ws'}://127.0.0.1:{self.port}/ws"

    def get(self, path):
        try:
            with urllib.request.urlopen(self.http + path, timeout=10, context=self.ssl) as r:
                return r.status, r.read().decode()
        except urllib.error.HTTPError as e:
            return e.code, e.read().decode(errors="replace")

    def metrics(self):
        status, text = self.get("/metrics")
        assert status == 200
        out = {}
        for line in text.splitlines():
            if line and not line.startswith("#"):
                name, value = line.rsplit(" ", 1)
                out[name] = float(value)
        return out

    def alive(self):
        return self.proc.poll() is None

    def stop(self, sig=signal.SIGTERM, timeout=20):
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        out = self.proc.stdout.read()
        self.proc.stdout.close()
        self.proc.stderr.close()
        self.dir.cleanup()
        return self.proc.returncode, out
