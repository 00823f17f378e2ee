#!/usr/bin/env bash
# The control loop's wake-up jitter against the machine's own wake-up latency (cyclictest), in
# the same run, with the same settings: SCHED_FIFO priority 80, mlockall, the PM QoS request
# for 0 us (/dev/cpu_dma_latency, which cyclictest holds by default), one thread at RATE Hz.
# Both distributions are printed side by side with their ratio; nothing is asserted (speed is
# measured, not tested). Needs root (or CAP_SYS_NICE) and Debian's rt-tests.
#
#   scripts/timing_vs_cyclictest.sh [RATE_HZ] [SECONDS] [ROUNDS]
#
# CPU=N pins both to CPU N (default: the last one), so neither migrates between runs.
set -euo pipefail
cd "$(dirname "$0")/.."
RATE=${1:-1000}
SECS=${2:-10}
ROUNDS=${3:-3}
OUT=${OUT:-target/timing}
mkdir -p "$OUT"
command -v cyclictest >/dev/null || { echo "cyclictest not found: apt-get install rt-tests" >&2; exit 2; }
cargo build --release -q -p onboard
CPU=${CPU:-$(( $(nproc) - 1 ))}
INTERVAL_US=$((1000000 / RATE))
LOOPS=$((RATE * SECS))
for r in $(seq 1 "$ROUNDS"); do
  # Alternate the order, so that neither always runs on a warmer or a noisier machine.
  if (( r % 2 )); then order="cyclictest onboard"; else order="onboard cyclictest"; fi
  for what in $order; do
    case $what in
      cyclictest)
        cyclictest -q -m -p 80 -a "$CPU" -i "$INTERVAL_US" -l "$LOOPS" -h 100000 \
          --histfile="$OUT/cyclictest_$r.hist" > /dev/null ;;
      onboard)
        ./target/release/onboard timing --rate "$RATE" --seconds "$SECS" --realtime --cpu "$CPU" --json \
          2> "$OUT/onboard_$r.log" | tail -1 > "$OUT/onboard_$r.json" ;;
    esac
  done
done
python3 scripts/timing_compare.py "$OUT" "$ROUNDS" "$RATE" "$SECS" "$(uptime), CPU $CPU"
