#!/usr/bin/env bash
# Headless Chromium for the live view's real-browser test (tests/integration/test_live_browser.py;
# Debian 12's chromium). Nothing happens when it is present; when it is missing it is
# installed with apt if this runs as root on a machine with apt-get (CI: a fresh Debian),
# and otherwise this stops with the command to run. Never a silent skip: `make test` runs
# the browser test.
set -euo pipefail
PACKAGES=(chromium)
BROWSER=/usr/bin/chromium

if [ -x "$BROWSER" ]; then
  exit 0
fi
if [ "$(id -u)" -ne 0 ] || ! command -v apt-get >/dev/null; then
  echo "headless browser missing ($BROWSER): install it, as root on Debian/Ubuntu:" >&2
  echo "  apt-get update && apt-get install -y --no-install-recommends ${PACKAGES[*]}" >&2
  exit 1
fi
echo "headless browser missing ($BROWSER): installing ${PACKAGES[*]} with apt (~1-2 min)"
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
apt-get install -y -qq --no-install-recommends "${PACKAGES[@]}" >/dev/null
if ! "$BROWSER" --version >/dev/null 2>&1; then
  echo "headless browser still missing or broken after apt: $BROWSER" >&2
  exit 1
fi
