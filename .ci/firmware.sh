#!/usr/bin/env bash
# CI for the reference bridge firmware (firmware/): installs the toolchain when missing
# (Debian packages), builds and unit-tests the C core on the host, builds the ATmega2560
# images and the simavr harness, and runs the Python drivers' end-to-end tests against the
# host build and the simulated MCU. Called by .ci/run after the venv exists; runs alone too
# (PYTHON=... .ci/firmware.sh). Takes well under two minutes on a warm machine.
set -euo pipefail
cd "$(dirname "$0")/.."
start=$(date +%s)
PYTHON=${PYTHON:-.venv/bin/python}
[ -x "$PYTHON" ] || PYTHON=python3

# tool or file -> Debian package
need=()
command -v gcc >/dev/null || need+=(gcc)
command -v make >/dev/null || need+=(make)
command -v avr-gcc >/dev/null || need+=(gcc-avr)
[ -f /usr/lib/avr/include/avr/io.h ] || need+=(avr-libc)
command -v avr-objcopy >/dev/null || need+=(binutils-avr)
[ -f /usr/include/simavr/sim_avr.h ] || need+=(libsimavr-dev)
[ -f /usr/include/libelf.h ] || [ -f /usr/include/gelf.h ] || need+=(libelf-dev)
avr=1
if [ ${#need[@]} -gt 0 ]; then
    echo "ci-firmware: installing ${need[*]}"
    if [ "$(id -u)" -ne 0 ] && ! command -v sudo >/dev/null; then
        echo "ci-firmware: SKIP installing: not root and no sudo"
        install_ok=0
    else
        SUDO=$([ "$(id -u)" -eq 0 ] && echo "" || echo "sudo")
        if { $SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${need[@]}"; } \
            >/tmp/handctl-firmware-apt.log 2>&1; then
            install_ok=1
        else
            install_ok=0
            echo "ci-firmware: warning: apt-get could not install ${need[*]} (see /tmp/handctl-firmware-apt.log)"
        fi
    fi
    if ! command -v gcc >/dev/null || ! command -v make >/dev/null; then
        echo "ci-firmware: SKIP: no gcc/make and they could not be installed; the firmware was not built or tested"
        exit 0
    fi
    if [ "$install_ok" -eq 0 ] || ! command -v avr-gcc >/dev/null || [ ! -f /usr/include/simavr/sim_avr.h ]; then
        echo "ci-firmware: SKIP the ATmega2560 build and the simavr run: gcc-avr / avr-libc / libsimavr-dev missing"
        avr=0
    fi
fi

echo "ci-firmware: host build + C unit tests"
make -s -C firmware clean
make -s -C firmware host test
if [ "$avr" -eq 1 ]; then
    echo "ci-firmware: ATmega2560 images + simavr harness"
    make -s -C firmware avr simavr
    avr-size firmware/build/avr/*.elf
fi

echo "ci-firmware: drivers against the Python emulator, the host build and the simavr run"
PYTHONPATH=$PWD "$PYTHON" -m pytest -q -p no:cacheprovider tests/firmware tests/bridge tests/fsrband tests/semglove
echo "ci-firmware: done in $(( $(date +%s) - start )) s"
