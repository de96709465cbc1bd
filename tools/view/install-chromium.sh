#!/usr/bin/env bash
# Install Debian's `chromium` (headless screenshots of `graspsynth view`
# pages in tests/view_html.rs; called by .ci/run and by that test when
# chromium is missing). Needs apt-get and root (or sudo without a password).
set -euo pipefail
command -v chromium >/dev/null && exit 0
if [ "$(id -u)" = 0 ]; then sudo=; else sudo="sudo -n"; fi
command -v apt-get >/dev/null || { echo "install-chromium.sh: no apt-get: install Chromium yourself (or set GRASPSYNTH_SKIP_BROWSER=1)" >&2; exit 1; }
$sudo apt-get update
DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y --no-install-recommends chromium
