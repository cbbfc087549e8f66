#!/usr/bin/env bash
# Installs what Raystream needs (Debian packages from docker/packages.txt), builds it,
# then does what was asked:
#
#   ./setup.sh          install + build (Release, x86-64-v3) into build/
#   ./setup.sh run      ... then start the server on the default scene (http://127.0.0.1:8080)
#   ./setup.sh test     ... then run every test (ctest)
#   ./setup.sh sanitize install + build with ASan + UBSan into build-asan/, run the C++ and
#                       Python tests (not the browser's) under it
#   ./setup.sh tsan     the same with ThreadSanitizer into build-tsan/ (server, scheduler)
#   ./setup.sh fuzz [S] install + build the libFuzzer targets (clang, ASan + UBSan) into
#                       build-fuzz/, run each for S seconds (default 600), print the stats
#
# `test` also builds build-fuzz/ and runs each fuzz target's short run (ctest -R fuzz).
# Safe to re-run: packages already installed are skipped, the build is incremental.
set -euo pipefail
cd "$(dirname "$0")"

what=${1:-build}
case "$what" in
  build|run|test|sanitize|tsan|fuzz) ;;
  -h|--help) sed -n '2,16p' "$0"; exit 0 ;;
  *) echo "setup.sh: unknown command '$what' (allowed: build, run, test, sanitize, tsan, fuzz)" >&2; exit 2 ;;
esac

# Which package groups of docker/packages.txt this command needs.
groups="build run"
case "$what" in test|sanitize|tsan|fuzz) groups="build run test" ;; esac

wanted=()
while read -r group pkg; do
  case "$group" in ''|'#'*) continue ;; esac
  for g in $groups; do [ "$g" = "$group" ] && wanted+=("$pkg"); done
done < docker/packages.txt

missing=()
for p in "${wanted[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup.sh: installing ${#missing[@]} Debian packages: ${missing[*]}"
  sudo=""
  [ "$(id -u)" -ne 0 ] && sudo="sudo"
  $sudo env DEBIAN_FRONTEND=noninteractive apt-get update -qq
  $sudo env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${missing[@]}" >/dev/null
fi

# The web client needs Node.js >= 18 with npm: a machine's own, else Debian's (group web).
if ! command -v npm >/dev/null 2>&1; then
  web=()
  while read -r group pkg; do [ "$group" = web ] && web+=("$pkg"); done < docker/packages.txt
  echo "setup.sh: npm not found; installing Debian's ${web[*]}"
  sudo=""
  [ "$(id -u)" -ne 0 ] && sudo="sudo"
  $sudo env DEBIAN_FRONTEND=noninteractive apt-get update -qq
  $sudo env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${web[@]}" >/dev/null
fi

jobs=$(nproc)

# Sanitizer builds: their own build folder, the C++ and Python tests (the browser tests
# need no sanitized server of their own: they drive the same server code paths).
if [ "$what" = sanitize ] || [ "$what" = tsan ]; then
  if [ "$what" = sanitize ]; then dir=build-asan; kind=address; else dir=build-tsan; kind=thread; fi
  cmake -S . -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DRAYSTREAM_SANITIZE=$kind >/dev/null
  cmake --build "$dir" -j "$jobs"
  export RAYSTREAM_SANITIZED=$kind  # tests loosen memory bounds (ASan's quarantine holds freed memory)
  export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:strict_string_checks=1
  export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
  export TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1 suppressions=$PWD/tests/tsan.supp"
  exec ctest --test-dir "$dir" --output-on-failure -j "$jobs" -E '^web\.' "${@:2}"
fi

# The fuzz build: clang (Debian's clang + libclang-rt-14-dev), the server libraries and
# tests/fuzz only.
build_fuzz() {
  CC=clang CXX=clang++ cmake -S . -B build-fuzz -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DRAYSTREAM_FUZZ=ON >/dev/null
  cmake --build build-fuzz -j "$jobs" --target fuzz_all
}
if [ "$what" = fuzz ]; then
  build_fuzz
  seconds=${2:-600}
  for name in message nifti vtk raw surface points hdf5; do
    tests/fuzz/run_fuzz.sh "build-fuzz/bin/fuzz_$name" "$name" build-fuzz/fuzz-work -max_total_time="$seconds" "${@:3}"
  done
  exit 0
fi

cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j "$jobs"

# The casting demo (configs/scenes/casting.json): a gmsh mold and a synthetic filling
# simulation beside the scene, made once (about 10 s; again when it predates the velocity).
if ! grep -q '"velocity\[0\]"' configs/scenes/casting/sim.raw.json 2>/dev/null; then
  /usr/bin/python3 tests/data/make_casting.py configs/scenes/casting
fi

# The particles demo (configs/scenes/particles.json): 30 000 particles swirling round the
# brain over 48 steps, a VTK file series beside the scene (about 1 s, 54 MB). The box is the
# brain's in its RAS frame (ch2better's sform); made again when it changes.
particles_box=-75,-107,-69.5,75,77.5,88
if [ ! -f configs/scenes/particles/swirl.vtp.series ] || [ "$(cat configs/scenes/particles/box 2>/dev/null)" != "$particles_box" ]; then
  /usr/bin/python3 tests/data/make_particles.py configs/scenes/particles/swirl.vtp.series \
    --count 30000 --steps 48 --box="$particles_box" --missing 0.03
  echo "$particles_box" > configs/scenes/particles/box
fi

# The browser client (web/ -> web/dist, served by the server): locked npm packages.
if [ ! -d web/node_modules ] || [ web/package-lock.json -nt web/node_modules/.package-lock.json ]; then
  (cd web && npm ci --no-audit --no-fund --loglevel=error)
fi
(cd web && npm run --silent build)

case "$what" in
  run)
    echo "setup.sh: starting the server; open the scene 'default' (Ctrl-C stops it)"
    exec ./build/bin/raystream serve --config configs/server.json
    ;;
  test)
    build_fuzz
    status=0
    ctest --test-dir build --output-on-failure -j "$jobs" || status=$?
    ctest --test-dir build-fuzz --output-on-failure -j "$jobs" || status=$?
    exit $status
    ;;
esac
