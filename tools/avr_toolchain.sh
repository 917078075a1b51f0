#!/usr/bin/env bash
# The AVR toolchain and simavr that firmware/ builds with (Debian 12 packages). Nothing
# happens when they are present; when one is missing it is installed with apt if this runs
# as root on a machine with apt-get (CI: a fresh Debian), and otherwise this stops with
# the command to run. Never a silent skip: `make test` runs the firmware's tests.
set -euo pipefail
PACKAGES=(gcc-avr avr-libc simavr libsimavr-dev libelf-dev pkg-config)

missing() {
  command -v avr-gcc >/dev/null || echo gcc-avr
  test -f /usr/lib/avr/include/avr/io.h || echo avr-libc
  command -v pkg-config >/dev/null || echo pkg-config
  { command -v pkg-config >/dev/null && pkg-config --exists simavr; } || echo libsimavr-dev
  test -f /usr/include/libelf.h || echo libelf-dev
}

need=$(missing | sort -u | tr '\n' ' ')
if [ -z "${need// /}" ]; then
  exit 0
fi
if [ "$(id -u)" -ne 0 ] || ! command -v apt-get >/dev/null; then
  echo "firmware toolchain missing (${need% }): install it, as root on Debian/Ubuntu:" >&2
  echo "  apt-get update && apt-get install -y --no-install-recommends ${PACKAGES[*]}" >&2
  exit 1
fi
echo "firmware toolchain missing (${need% }): installing ${PACKAGES[*]} with apt (~30 s)"
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
apt-get install -y -qq --no-install-recommends "${PACKAGES[@]}" >/dev/null
still=$(missing | sort -u | tr '\n' ' ')
if [ -n "${still// /}" ]; then
  echo "firmware toolchain still missing after apt: ${still% }" >&2
  exit 1
fi
