#!/usr/bin/env bash
# The long fuzz runs (issue 9): every target in fuzz/fuzz_targets for at least RUNS executions
# (10^6 by default), one after another on one core, then one line per target with its
# executions, time and crashes. Not part of CI: CI runs the short seeded mutation loops of the
# same parsers on the stable toolchain (`parsers_never_panic` tests).
#
#   scripts/fuzz_long.sh [TARGET...]        # all targets when none is named
#   RUNS=100000 scripts/fuzz_long.sh rss_csv
#
# Needs cargo-fuzz (`cargo install cargo-fuzz`); libFuzzer needs nightly features, so the stable
# toolchain is told to allow them (RUSTC_BOOTSTRAP=1). Debug assertions are on (-a), so an
# arithmetic overflow is a crash as it is in a test build; SANITIZER (default none: the parsers
# are safe Rust) may be set to address. Seeds come from the repository's own files of each
# format; corpora and crash artifacts stay under fuzz/ (ignored by git). Exit 1 when any target
# crashed.
set -u
cd "$(dirname "$0")/.."
RUNS=${RUNS:-1000000}
SANITIZER=${SANITIZER:-none}
export RUSTC_BOOTSTRAP=1

targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
    for f in fuzz/fuzz_targets/*.rs; do targets+=("$(basename "$f" .rs)"); done
fi

# Seeds: the repository's files of each target's format.
seed() {
    local t=$1 dir=fuzz/corpus/$1
    mkdir -p "$dir"
    case $t in
        mission_toml) cp config/missions/*.toml tests/missions/*.toml "$dir"/ ;;
        robot_toml) cp config/robots/*.toml "$dir"/ ;;
        world_json) cp onboard/formation/worlds/*.json "$dir"/ ;;
        nl80211_reply) cp onboard/drivers/tests/fixtures/*.nlmsg "$dir"/ ;;
        proc_net_wireless) cp onboard/drivers/tests/fixtures/proc_net_wireless*.txt "$dir"/ ;;
    esac
}

summary=()
failed=0
for t in "${targets[@]}"; do
    seed "$t"
    log=fuzz/artifacts/$t.log
    mkdir -p fuzz/artifacts/"$t"
    stamp=fuzz/artifacts/$t.start
    touch "$stamp"
    start=$(date +%s)
    cargo fuzz run -a -s "$SANITIZER" "$t" -- -runs="$RUNS" -timeout=10 >"$log" 2>&1
    rc=$?
    secs=$(($(date +%s) - start))
    # libFuzzer's last words: "Done N runs in S second(s)" on success.
    execs=$(grep -o 'Done [0-9]* runs' "$log" | tail -1 | grep -o '[0-9]*')
    if [ -z "$execs" ]; then
        # A crash stops the run: its last status line has the executions so far.
        execs=$(grep -o '^#[0-9]*' "$log" | tail -1 | tr -d '#')
    fi
    crashes=$(find fuzz/artifacts/"$t" -maxdepth 1 -type f -newer "$stamp" \( -name 'crash-*' -o -name 'timeout-*' -o -name 'oom-*' \) | wc -l)
    line=$(printf '%-24s executions %10s  time %5ss  crashes %s  exit %s' "$t" "${execs:-?}" "$secs" "$crashes" "$rc")
    echo "$line"
    summary+=("$line")
    if [ "$rc" -ne 0 ] || [ "$crashes" -ne 0 ]; then failed=1; fi
done
echo
echo "fuzz_long: RUNS=$RUNS sanitizer=$SANITIZER"
printf '%s\n' "${summary[@]}"
exit $failed
