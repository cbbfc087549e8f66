#!/usr/bin/env bash
# Installs what Raystream needs (Debian packages from docker/packages.txt), builds it,
# then does what was asked:
#
#   ./setup.sh          install + build (Release, x86-64-v3) into build/
#   ./setup.sh run      ... then start the server on the default scene (http://127.0.0.1:8080)
#   ./setup.sh test     ... then run every test (ctest)
#
# Safe to re-run: packages already installed are skipped, the build is incremental.
set -euo pipefail
cd "$(dirname "$0")"

what=${1:-build}
case "$what" in
  build|run|test) ;;
  -h|--help) sed -n '2,9p' "$0"; exit 0 ;;
  *) echo "setup.sh: unknown command '$what' (allowed: build, run, test)" >&2; exit 2 ;;
esac

# Which package groups of docker/packages.txt this command needs.
groups="build run"
[ "$what" = test ] && groups="build run test"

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
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j "$jobs"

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
    ctest --test-dir build --output-on-failure -j "$jobs"
    ;;
esac
