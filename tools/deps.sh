#!/bin/sh
# deps.sh - make sure the Debian packages evtorque builds and tests with are installed.
# As root it installs what is missing; otherwise it prints the exact apt-get line and fails.
# Usage: deps.sh [EXTRA_PACKAGE...]  (e.g. valgrind for make test-valgrind)
set -eu
PACKAGES="gcc make cmake pkg-config libcjson-dev nettle-dev libmicrohttpd-dev libsqlite3-dev python3 python3-yaml nginx-light chromium $*"
# Node.js and npm for the dashboard's Plotly and the browser tests, unless already installed.
command -v node >/dev/null 2>&1 || PACKAGES="$PACKAGES nodejs"
command -v npm >/dev/null 2>&1 || PACKAGES="$PACKAGES npm"

if ! command -v dpkg-query >/dev/null 2>&1; then
    echo "deps: not a Debian system; make sure these (or their equivalents) are installed: $PACKAGES" >&2
    exit 0
fi
missing=""
for p in $PACKAGES; do
    if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
        missing="$missing $p"
    fi
done
[ -z "$missing" ] && exit 0
if [ "$(id -u)" -ne 0 ]; then
    echo "deps: missing Debian packages. Install them with:" >&2
    echo "  sudo apt-get install -y$missing" >&2
    exit 1
fi
echo "deps: installing$missing" >&2
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
# shellcheck disable=SC2086
apt-get install -y -qq --no-install-recommends $missing
