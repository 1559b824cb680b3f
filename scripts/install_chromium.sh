#!/usr/bin/env bash
# The HTML-report test renders the page in headless Chromium (Debian's package).
# Best effort: when it cannot be installed, that one test skips and says why.
set -uo pipefail
command -v chromium >/dev/null 2>&1 && exit 0
if [ "$(id -u)" = 0 ]; then SUDO=""; else SUDO="sudo"; fi
echo "setup: installing Debian's chromium for the HTML-report test"
$SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq chromium >/dev/null \
    || echo "setup: chromium could not be installed; the HTML screenshot test will skip" >&2
exit 0
