#!/usr/bin/env bash
# Ingest benchmark: a 1-hour, 50 Hz simulated log (~576k messages), then
# `sttlog bench ingest` (FlightLog build vs plain mcap_ros2 decoding, peak memory).
# Usage: benchmarks/ingest.sh [WORKDIR]   (default: a temp folder; the log is ~34 MB)
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
work="${1:-$(mktemp -d)}"
log="$work/hour.mcap"
if [ ! -f "$log" ]; then
  "$here/.venv/bin/sttlog" simulate --out "$log" --duration 3600 --seed 7
fi
"$here/.venv/bin/sttlog" bench ingest "$log" --runs 7 --baseline-runs 3 "${@:2}"
