#!/usr/bin/env bash
# Screenshot an HTML report in headless Chromium (Debian package "chromium").
#   scripts/screenshot_report.sh REPORT.html OUT.png [WIDTH,HEIGHT]
# Network is off by the flags below; a self-contained report still renders fully.
set -euo pipefail
if [[ $# -lt 2 ]]; then
    echo "usage: $0 REPORT.html OUT.png [WIDTH,HEIGHT]" >&2
    exit 2
fi
report=$(realpath "$1")
out=$(realpath -m "$2")
size=${3:-1200,3000}
browser=$(command -v chromium || command -v chromium-browser || true)
if [[ -z "$browser" ]]; then
    echo "$0: chromium not found (apt-get install -y chromium)" >&2
    exit 3
fi
profile=$(mktemp -d)
trap 'rm -rf "$profile"' EXIT
"$browser" --headless --no-sandbox --disable-gpu --disable-quic --no-first-run \
    --disable-background-networking --disable-component-update --disable-sync \
    --user-data-dir="$profile" --screenshot="$out" --window-size="$size" \
    "file://$report" >/dev/null 2>&1
test -s "$out"
echo "$out"
