"""The short load run of the test suite (ctest load.short): scripted orbiting clients, slow
readers and idle connections against a real server for about half a minute. Assertions on
correctness and bounded memory only, never on speed (shared, noisy machines): zero errors,
no connection dropped, every client served (slow readers too), idle connections still
answered, the server alive and stopping cleanly, resident memory not growing.

Run by ctest (tests/CMakeLists.txt) with RAYSTREAM_BIN and RAYSTREAM_ROOT set.
"""
import os
import tempfile
import unittest

import load

HAVE_DATA = os.path.exists("/usr/share/mricron/templates/ch2better.nii.gz")


@unittest.skipUnless(HAVE_DATA, "mricron-data is not installed")
class ShortLoad(unittest.TestCase):
    def test_clients_slow_readers_and_idle_connections(self):
        with tempfile.TemporaryDirectory(prefix="raystream-load-test-") as out:
            r = load.main(["--clients", "12", "--slow", "2", "--idle", "64", "--seconds", "20",
                           "--size", "128x128", "--rate", "20", "--out", out])
            self.assertTrue(os.path.getsize(os.path.join(out, "load.png")) > 1000)
        self.assertTrue(r["server_alive"])
        self.assertEqual(r["server_exit"], 0)
        self.assertEqual(r["errors"], 0, [c for c in r["per_client"] if c["errors"]])
        self.assertEqual(r["closed_early"], 0)
        for c in r["per_client"]:
            self.assertGreater(c["frames"], 0, c)  # every client served, slow readers too
        self.assertEqual(r["idle_ok"], 64, r["idle_failed"])
        # Memory: the steady state does not grow (trees and data are loaded once, frames
        # queued per session are bounded); 20 % leaves room for allocator noise.
        self.assertLess(r["rss_growth"], 0.20, r["rss_mb"])


if __name__ == "__main__":
    unittest.main()
