#!/usr/bin/env bash
# Runs every mission with the onboard of BASE_REV and with this checkout's, and compares their
# JSON figures field by field (scripts/compare_figures.py): a refactor must leave them alone.
#
#   scripts/compare_figures.sh BASE_REV
#
# BASE_REV is built in a temporary git worktree (release profile, its own target directory
# under target/compare); the reports land in target/compare/{before,after}.
set -euo pipefail
cd "$(dirname "$0")/.."
BASE=${1:?usage: scripts/compare_figures.sh BASE_REV}
OUT=target/compare
rm -rf "$OUT/before" "$OUT/after"
mkdir -p "$OUT/before" "$OUT/after"
tree="$OUT/base-tree"
git worktree remove --force "$tree" 2>/dev/null || true
git worktree add -q --detach "$tree" "$BASE"
trap 'git worktree remove --force "$tree" 2>/dev/null || true' EXIT
(cd "$tree" && CARGO_TARGET_DIR="$PWD/../base-target" cargo build --release -q -p onboard)
cargo build --release -q -p onboard
run_all() { # BINARY DIR
  for m in demo doa_eval formation_carry; do
    "$1" sim "config/missions/$m.toml" --json > "$2/$m.json" 2> "$2/$m.err" || true
  done
  for m in rcamp_scenario1 rcamp_scenario2 rcamp_scenario3; do
    "$1" sim "config/missions/$m.toml" --json --out "$2/out_$m" > "$2/$m.json" 2> "$2/$m.err" || true
  done
  for m in two_goals odometry_dropout planner_outage goal_blocked; do
    "$1" sim "tests/missions/$m.toml" --json > "$2/$m.json" 2> "$2/$m.err" || true
  done
}
# Each binary reads the mission and robot files of its own tree (their format may have changed).
(cd "$tree" && run_all "$PWD/../base-target/release/onboard" "$PWD/../before")
run_all ./target/release/onboard "$OUT/after"
python3 scripts/compare_figures.py "$OUT/before" "$OUT/after"
