#!/usr/bin/env bash
# The browser of the report test (tests/report/test_browser.py): Debian's Chromium, driven by
# Playwright (the dev extra) through its executable; Playwright's own browser downloads are not
# used. scripts/test.sh runs this before the test suite.
set -euo pipefail
if command -v chromium >/dev/null; then
  exit 0
fi
echo "setup-browser: installing chromium (apt)"
SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq chromium >/dev/null
