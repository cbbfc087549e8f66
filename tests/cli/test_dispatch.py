"""Runtime CPU dispatch of the render kernels (issue 17; server/src/render/kernels/kernel_isa.h).

One binary runs AVX-512 kernels where the CPU has them and AVX2 kernels elsewhere. Checked
here on the built binary:
  - no AVX-512 instruction can run outside the AVX-512 kernels: every function holding an
    EVEX-encoded instruction is a local symbol (of the one object whose symbols were made
    local), so the linker cannot have chosen it for a baseline caller;
  - the path in use is named by `raystream version`, the bench JSON ("isa") and /healthz;
  - RAYSTREAM_ISA=avx2 forces the AVX2 path; a bad value, or avx512 on a CPU without it, is
    a clear error before any work.
Run: cd tests/cli && RAYSTREAM_BIN=... python3 -m unittest -v test_dispatch
"""
import json
import os
import re
import shutil
import subprocess
import sys
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.environ.get("RAYSTREAM_ROOT", os.path.abspath(os.path.join(HERE, "..", "..")))
BIN = os.environ.get("RAYSTREAM_BIN", os.path.join(ROOT, "build", "bin", "raystream"))
sys.path.insert(0, os.path.join(ROOT, "tests", "integration"))


def cpu_has_avx512():
    try:
        with open("/proc/cpuinfo") as f:
            flags = next((line for line in f if line.startswith("flags")), "").split()
    except OSError:
        return False
    return all(f in flags for f in ("avx512f", "avx512bw", "avx512cd", "avx512dq", "avx512vl"))


def run(*args, isa=None, check=True):
    env = dict(os.environ)
    env.pop("RAYSTREAM_ISA", None)
    if isa is not None:
        env["RAYSTREAM_ISA"] = isa
    p = subprocess.run([BIN, *args], capture_output=True, text=True, env=env, timeout=300)
    if check and p.returncode != 0:
        raise AssertionError(f"{args} failed ({p.returncode}): {p.stderr}")
    return p


# 64-bit mode: 0x62 as the first byte after optional address-size or segment prefixes is
# EVEX (AVX-512); the legacy 66/F2/F3 and REX prefixes are not allowed before it.
EVEX = re.compile(r"^(?:(?:67|2e|3e|26|36|64|65) )*62 ")
LINE = re.compile(r"^\s*[0-9a-f]+:\t([0-9a-f ]+?)\s*\t\S")
FUNC = re.compile(r"^([0-9a-f]+) <(.+)>:$")


def evex_functions(binary):
    """(address, name) of the functions of binary that hold an EVEX-encoded instruction."""
    out = subprocess.run(["objdump", "-d", "-w", binary],
                         capture_output=True, text=True, check=True).stdout
    found, current = set(), None
    for line in out.splitlines():
        m = FUNC.match(line)
        if m:
            current = (int(m.group(1), 16), m.group(2))
            continue
        m = LINE.match(line)
        if m and current and EVEX.match(m.group(1) + " "):
            found.add(current)
    return found


def symbol_bindings(binary):
    """(address, name) -> nm type letter (t: local text, T/W: global or weak). A name can
    be there twice: the AVX-512 object's local copy and the baseline's global one."""
    out = subprocess.run(["nm", binary], capture_output=True, text=True, check=True).stdout
    kinds = {}
    for line in out.splitlines():
        parts = line.split()
        if len(parts) == 3:
            kinds[(int(parts[0], 16), parts[2])] = parts[1]
    return kinds


class Dispatch(unittest.TestCase):
    def test_avx512_code_is_only_in_local_functions(self):
        if not shutil.which("objdump"):
            self.skipTest("objdump (binutils) is not installed")
        version = run("version").stdout
        built = "avx2 and avx512" in version
        evex = evex_functions(BIN)
        if not built:
            self.assertEqual(evex, set(), "AVX-512 instructions in a binary built without the AVX-512 kernels")
            return
        # The AVX-512 kernels are there (thousands of instructions in hundreds of functions)...
        self.assertGreater(len(evex), 20, "the AVX-512 kernels hold almost no AVX-512 code")
        # ... and every function holding them is local: none can stand in for a baseline copy.
        kinds = symbol_bindings(BIN)
        shared = sorted(name for (addr, name) in evex if kinds.get((addr, name), "?") != "t")
        self.assertEqual(shared, [], f"{len(shared)} functions with AVX-512 code are global or weak: "
                                     f"{shared[:5]}")

    def test_version_names_the_paths(self):
        out = run("version").stdout.splitlines()[0]
        self.assertRegex(out, r"kernels for avx2( and avx512)?; running (avx2|avx512)$")
        expected = "avx512" if ("and avx512" in out and cpu_has_avx512()) else "avx2"
        self.assertTrue(out.endswith("running " + expected), out)
        forced = run("version", isa="avx2").stdout.splitlines()[0]
        self.assertTrue(forced.endswith("running avx2 (RAYSTREAM_ISA)"), forced)

    def test_bad_values_are_clear_errors_before_any_work(self):
        for cmd in (["version"], ["info", "gen:sphere:9"], ["serve", "--port", "0"]):
            p = run(*cmd, isa="sse4", check=False)
            self.assertEqual(p.returncode, 1, p.stderr)
            self.assertIn("RAYSTREAM_ISA 'sse4' is not one of avx2, avx512, auto", p.stderr)
        p = run("version", isa="avx512", check=False)
        if cpu_has_avx512() and "and avx512" in run("version").stdout:
            self.assertEqual(p.returncode, 0, p.stderr)
            self.assertIn("running avx512 (RAYSTREAM_ISA)", p.stdout)
        else:
            self.assertEqual(p.returncode, 1)
            self.assertIn("RAYSTREAM_ISA=avx512, but", p.stderr)

    def test_bench_and_health_name_the_path(self):
        args = ["bench", "--data", "gen:marschner-lobb:33", "--mode", "iso", "--iso", "0.5", "--size", "64x64",
                "--frames", "2", "--json"]
        for isa in ["avx2"] + (["avx512"] if cpu_has_avx512() else []):
            p = run(*args, isa=isa)
            self.assertEqual(json.loads(p.stdout)["isa"], isa)
        default = json.loads(run(*args).stdout)["isa"]
        self.assertEqual(default, "avx512" if cpu_has_avx512() else "avx2")

        from server_fixture import RunningServer
        os.environ["RAYSTREAM_ISA"] = "avx2"
        try:
            server = RunningServer({})
        finally:
            del os.environ["RAYSTREAM_ISA"]
        try:
            status, text = server.get("/healthz")
            self.assertEqual(status, 200)
            self.assertEqual(json.loads(text)["isa"], "avx2")
        finally:
            server.stop()


if __name__ == "__main__":
    unittest.main()
