#!/usr/bin/env bash
# Every supported Python: the suite on the oldest (3.10) and the newest (3.13) Python, beside
# .ci/run's own run on the machine's python3. Each gets a fresh venv with ".[all,test]";
# 3.10 also gets pyrealsense2 2.53.1 through the realsense extra (wheels exist only up to
# 3.10), so the T265 tests run on the real library there (HANDCTL_REQUIRE_PYREALSENSE2=1 turns
# their skip into a failure). To keep CI time modest both runs leave out the `slow`
# evaluations (-m "not slow"); .ci/run runs those.
#
# Usage: .ci/pythons.sh [VERSION ...]   (default: 3.10 3.13); venvs go to $HANDCTL_PYTHONS_DIR
# (default /tmp/handctl-pythons); $HANDCTL_PYTHONS_PYTEST_ARGS adds pytest arguments (a quick
# check: HANDCTL_PYTHONS_PYTEST_ARGS=tests/t265 .ci/pythons.sh).
# Finds each interpreter as pythonX.Y on PATH or in ~/.pyenv/versions/X.Y.*; a version that
# is not on the machine fails the script (a supported Python that was not tested is a failure).
set -euo pipefail
cd "$(dirname "$0")/.."
versions=("$@")
[ ${#versions[@]} -gt 0 ] || versions=(3.10 3.13)

find_python() {
    local v=$1 candidate
    for candidate in "$(command -v "python$v" 2>/dev/null || true)" "$HOME"/.pyenv/versions/"$v".*/bin/python; do
        if [ -n "$candidate" ] && [ -x "$candidate" ] && "$candidate" -c \
            "import sys; sys.exit(0 if '%d.%d' % sys.version_info[:2] == '$v' else 1)" 2>/dev/null; then
            echo "$candidate"
            return 0
        fi
    done
    return 1
}

# pyrealsense2's binary links libusb-1.0; without it `import pyrealsense2` fails
if ! ldconfig -p 2>/dev/null | grep -q 'libusb-1\.0\.so'; then
    echo "pythons: installing libusb-1.0-0 (for pyrealsense2)"
    if ! { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libusb-1.0-0; } \
            >/tmp/handctl-apt-libusb.log 2>&1; then
        echo "pythons: warning: libusb-1.0-0 could not be installed (see /tmp/handctl-apt-libusb.log)"
    fi
fi

venvs=${HANDCTL_PYTHONS_DIR:-/tmp/handctl-pythons}  # outside the work tree
mkdir -p "$venvs"
status=0
for v in "${versions[@]}"; do
    start=$(date +%s)
    if ! py=$(find_python "$v"); then
        echo "pythons: error: Python $v not found (pythonX.Y on PATH or ~/.pyenv/versions/$v.*)"
        status=1
        continue
    fi
    venv="$venvs/py$v"
    rm -rf "$venv"
    "$py" -m venv "$venv"
    "$venv/bin/python" -m pip install -q --upgrade pip 2>&1 | grep -v "is ignored" || true
    set +e
    "$venv/bin/python" -m pip install -q -e ".[all,test]" 2>&1 | grep -v -E "is ignored|^$"
    install=${PIPESTATUS[0]}
    set -e
    if [ "$install" -ne 0 ]; then
        echo "pythons: error: pip install failed on Python $v (exit $install)"
        status=1
        continue
    fi
    require=""
    if "$venv/bin/python" -c "import sys; sys.exit(0 if sys.version_info[:2] <= (3, 10) else 1)"; then
        require=1  # the T265 tests must run on the real pyrealsense2 here, not skip
        "$venv/bin/python" -c "import pyrealsense2 as rs; print('pythons: pyrealsense2', rs.pyrealsense2.__version__)" \
            || { echo "pythons: error: pyrealsense2 does not import on Python $v"; status=1; continue; }
    fi
    "$venv/bin/python" -c "import handctl, sys; print('pythons: handctl', handctl.__version__, 'on Python', sys.version.split()[0])"
    set +e
    # shellcheck disable=SC2086  # HANDCTL_PYTHONS_PYTEST_ARGS: extra pytest words, e.g. a path for a quick check
    HANDCTL_REQUIRE_PYREALSENSE2=$require "$venv/bin/python" -m pytest -q -m "not slow" -p no:cacheprovider \
        ${HANDCTL_PYTHONS_PYTEST_ARGS:-}
    code=$?
    set -e
    if [ "$code" -ne 0 ]; then
        echo "pythons: tests failed on Python $v (pytest exit $code)"
        status=1
    else
        echo "pythons: Python $v passed in $(( $(date +%s) - start )) s"
    fi
done
exit $status
