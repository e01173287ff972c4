#!/usr/bin/env bash
# Round-trip latency of the plant/controller split over iceoryx2 (issue 6), next
# to the in-process controller tick, all from the release binary's own summaries.
#
#   ./scripts/bench_ipc.sh [DURATION_S]     # default 30 s of walk-10s (held after 10 s)
#
# Prints the in-process tick (poise run), then lockstep and real-time runs of
# poise plant + poise controller in a namespace of their own, then a lockstep
# run of the humanoid pair (a 2-step G1 walk). The machine's load
# is printed too: numbers taken under load are not idle numbers.
set -euo pipefail
cd "$(dirname "$0")/.."
duration="${1:-30}"
cargo build --release --quiet --bin poise
bin=target/release/poise
ns="bench-$$"
tmp="$(mktemp -d)"
trap 'kill $(jobs -p) 2>/dev/null || true; rm -rf "$tmp"' EXIT

echo "==> load: $(cut -d' ' -f1-3 /proc/loadavg)"
echo "==> in process (poise run --duration $duration)"
"$bin" run --duration "$duration" | grep "controller tick"
for mode in lockstep realtime; do
  echo "==> $mode (poise plant --mode $mode + poise controller, --duration $duration)"
  "$bin" controller --namespace "$ns-$mode" --duration "$duration" --max-idle 30 > "$tmp/controller.log" 2>&1 &
  "$bin" plant --namespace "$ns-$mode" --mode "$mode" --duration "$duration" 2>&1 | grep "plant:"
  wait
done
echo "==> humanoid lockstep (poise plant --robot g1 --scenario g1-walk --steps 2 + poise controller --robot g1)"
"$bin" controller --robot g1 --namespace "$ns-g1" --max-idle 30 > "$tmp/controller.log" 2>&1 &
"$bin" plant --robot g1 --scenario g1-walk --steps 2 --namespace "$ns-g1" 2>&1 | grep "plant:"
wait
echo "==> load: $(cut -d' ' -f1-3 /proc/loadavg)"
