#!/bin/sh
# deps.sh - make sure the Debian packages evtorque needs are installed, by what they are for:
#   build      compiling the C code: the compiler, CMake and the -dev packages only
#   dashboard  Node.js and npm for the dashboard's Plotly (npm ci with the lockfile)
#   test       running the tests: build + dashboard + Python with pytest, PyYAML and jsonschema, Debian's
#              chromium for the browser tests, nginx for the scale-out test
# Any other argument is a package to add (e.g. valgrind, clang-format). With no argument: test.
# As root it installs what is missing; otherwise it prints the exact apt-get line and fails.
# Usage: deps.sh [build|dashboard|test]... [PACKAGE...]
set -eu
BUILD="gcc g++ make cmake pkg-config libcjson-dev nettle-dev libdouble-conversion-dev libmicrohttpd-dev libsqlite3-dev libmimalloc-dev"
DASHBOARD=""
# Node.js and npm, unless already installed (the machine may have its own).
command -v node >/dev/null 2>&1 || DASHBOARD="$DASHBOARD nodejs"
command -v npm >/dev/null 2>&1 || DASHBOARD="$DASHBOARD npm"
TEST="$BUILD $DASHBOARD python3 python3-yaml python3-pytest python3-jsonschema nginx-light chromium"

[ $# -eq 0 ] && set -- test
PACKAGES=""
for a in "$@"; do
    case "$a" in
    build) PACKAGES="$PACKAGES $BUILD" ;;
    dashboard) PACKAGES="$PACKAGES $DASHBOARD" ;;
    test) PACKAGES="$PACKAGES $TEST" ;;
    -*) echo "deps: unknown option $a" >&2; exit 2 ;;
    *) PACKAGES="$PACKAGES $a" ;;
    esac
done

if ! command -v dpkg-query >/dev/null 2>&1; then
    echo "deps: not a Debian system; make sure these (or their equivalents) are installed:$PACKAGES" >&2
    exit 0
fi
missing=""
for p in $PACKAGES; do
    case " $missing " in *" $p "*) continue ;; esac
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
