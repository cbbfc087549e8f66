"""A blocking WebSocket client over a plain socket (RFC 6455 framing by hand), for tests that
need what a library will not do: write without reading until TCP pushes back, send invalid
UTF-8 as text, read exactly the frames that arrive."""
import base64
import json
import os
import socket
import struct


class UpgradeRefused(ConnectionError):
    """The server answered the upgrade with another HTTP status (404, 503, ...)."""

    def __init__(self, status, head):
        super().__init__(f"upgrade refused: {head[:80]!r}")
        self.status = status


class RawWebSocket:
    def __init__(self, host, port, path="/ws", protocol="raystream", timeout=30.0):
        self.sock = socket.create_connection((host, port), timeout=timeout)
        key = base64.b64encode(os.urandom(16)).decode()
        request = (f"GET {path} HTTP/1.1\r\nHost: {host}:{port}\r\nUpgrade: websocket\r\n"
                   f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n"
                   f"Sec-WebSocket-Protocol: {protocol}\r\n\r\n")
        self.sock.sendall(request.encode())
        self.buf = b""
        while b"\r\n\r\n" not in self.buf:
            chunk = self.sock.recv(4096)
            if not chunk:
                self.sock.close()
                raise ConnectionError("closed during the handshake")
            self.buf += chunk
        head, self.buf = self.buf.split(b"\r\n\r\n", 1)
        status_line = head.split(b"\r\n")[0].split()
        self.status = int(status_line[1]) if len(status_line) > 1 and status_line[1].isdigit() else 0
        if self.status != 101:
            self.sock.close()
            raise UpgradeRefused(self.status, head)

    @staticmethod
    def frame(payload, opcode=1):
        """A masked client frame (opcode 1 text, 2 binary)."""
        mask = os.urandom(4)
        n = len(payload)
        if n < 126:
            head = struct.pack("!BB", 0x80 | opcode, 0x80 | n)
        elif n < 1 << 16:
            head = struct.pack("!BBH", 0x80 | opcode, 0x80 | 126, n)
        else:
            head = struct.pack("!BBQ", 0x80 | opcode, 0x80 | 127, n)
        masked = bytes(b ^ mask[i % 4] for i, b in enumerate(payload)) if n < 4096 else \
            (int.from_bytes(payload, "little") ^ int.from_bytes((mask * (n // 4 + 1))[:n], "little")).to_bytes(n, "little")
        return head + mask + masked

    def send_text(self, text):
        self.sock.sendall(self.frame(text.encode() if isinstance(text, str) else text, 1))

    def send_json(self, message):
        self.send_text(json.dumps(message))

    def try_send(self, data, timeout):
        """Writes a whole frame unless the socket stays full for `timeout` seconds: False then
        (the peer stopped reading); the frame may be partly written."""
        self.sock.settimeout(timeout)
        try:
            self.sock.sendall(data)
            return True
        except socket.timeout:
            return False
        finally:
            self.sock.settimeout(30.0)

    def _read(self, n):
        while len(self.buf) < n:
            chunk = self.sock.recv(1 << 16)
            if not chunk:
                raise ConnectionError("closed")
            self.buf += chunk
        out, self.buf = self.buf[:n], self.buf[n:]
        return out

    def recv(self):
        """(opcode, payload) of the next server frame (servers do not mask)."""
        b0, b1 = self._read(2)
        n = b1 & 0x7F
        if n == 126:
            n = struct.unpack("!H", self._read(2))[0]
        elif n == 127:
            n = struct.unpack("!Q", self._read(8))[0]
        return b0 & 0x0F, self._read(n)

    def recv_json(self):
        """The next text message as JSON (binary tiles are skipped); None on a close frame."""
        while True:
            op, payload = self.recv()
            if op == 1:
                return json.loads(payload)
            if op == 8:
                return None

    def close(self):
        self.sock.close()
