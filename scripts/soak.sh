#!/usr/bin/env bash
# The soak (issue 9; not in CI): CYCLES lock-step cycles (10^7 by default, 28 h of robot time)
# of the demo task set in one `onboard sim` process: the demo mission's world, robot file and
# graph, with the A* planner process in the loop, and an endless goal sequence (the demo's goal
# and its start in turn, more of them than the run can reach, so the run ends at its time
# limit, after exactly CYCLES cycles). The whole run is recorded and replayed at the end.
#
# Reports: cycles, wall time, allocations in any cycle (the loop's counting allocator), the RSS
# of the controller and of its planner sampled every SAMPLE_S seconds from /proc/PID/status
# (first, last, max, growth after the first tenth of the run), and the replay's verdict.
#
#   scripts/soak.sh                       # 10^7 cycles, dev profile (what the tests build)
#   CYCLES=100000 PROFILE=release scripts/soak.sh
#
# Output in target/soak/: the mission file, the record, rss.csv, sim.json, replay.json.
set -eu
cd "$(dirname "$0")/.."
CYCLES=${CYCLES:-10000000}
SAMPLE_S=${SAMPLE_S:-10}
PROFILE=${PROFILE:-dev}
OUT=${OUT:-target/soak}
mkdir -p "$OUT"
OUT=$(cd "$OUT" && pwd)

if [ "$PROFILE" = release ]; then
    cargo build --release -p onboard --bin onboard
    BIN=target/release/onboard
else
    cargo build -p onboard --bin onboard
    BIN=target/debug/onboard
fi

# The demo mission with its goal list made endless and its time limit CYCLES periods (100 Hz).
python3 - "$CYCLES" "$OUT/soak.toml" "$(pwd)/config/robots/ugv.toml" <<'EOF'
import re, sys
cycles, out, robot = int(sys.argv[1]), sys.argv[2], sys.argv[3]
text = open("config/missions/demo.toml").read()
# Each crossing takes more than 1000 cycles: more goals than the run can reach.
n = cycles // 1000 + 2
goals = ", ".join(
    "{ x = 36.0, y = 21.0, tolerance_m = 0.4 }" if k % 2 == 0 else "{ x = 2.0, y = 2.0, tolerance_m = 0.4 }"
    for k in range(n))
subs = [(r'^name = .*$', 'name = "soak_demo_yard"'),
        (r'^robot = .*$', f'robot = "{robot}"'),
        (r'^duration_s = .*$', f'duration_s = {(cycles - 1) / 100.0 - 0.001}'),
        (r'^goals = .*$', f'goals = [{goals}]')]
for pat, rep in subs:
    text, k = re.subn(pat, lambda m: rep, text, count=1, flags=re.M)
    assert k == 1, pat
open(out, "w").write(text)
EOF

rm -f "$OUT/soak.rec" "$OUT/rss.csv"
start=$(date +%s)
nice "$BIN" sim "$OUT/soak.toml" --json --record "$OUT/soak.rec" >"$OUT/sim.out" 2>"$OUT/sim.err" &
pid=$!
echo "t_s,controller_rss_kb,planner_rss_kb" >"$OUT/rss.csv"
rss() { awk '/^VmRSS:/ {print $2}' "/proc/$1/status" 2>/dev/null || echo 0; }
while kill -0 "$pid" 2>/dev/null; do
    child=$(pgrep -P "$pid" | head -1 || true)
    echo "$(($(date +%s) - start)),$(rss "$pid"),${child:+$(rss "$child")}" >>"$OUT/rss.csv"
    sleep "$SAMPLE_S"
done
set +e
wait "$pid"
sim_rc=$?
set -e
wall=$(($(date +%s) - start))
tail -1 "$OUT/sim.out" >"$OUT/sim.json" || true

rstart=$(date +%s)
set +e
nice "$BIN" replay "$OUT/soak.rec" --json >"$OUT/replay.out" 2>"$OUT/replay.err"
replay_rc=$?
set -e
tail -1 "$OUT/replay.out" >"$OUT/replay.json" || true
rwall=$(($(date +%s) - rstart))

python3 - "$OUT" "$sim_rc" "$wall" "$replay_rc" "$rwall" <<'EOF'
import csv, json, os, sys
out, sim_rc, wall, replay_rc, rwall = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4]), int(sys.argv[5])
def load(name):
    try:
        return json.load(open(os.path.join(out, name)))
    except Exception as e:
        return {"error": str(e)}
sim, rep = load("sim.json"), load("replay.json")
rows = [r for r in csv.DictReader(open(os.path.join(out, "rss.csv"))) if r["controller_rss_kb"] not in ("", "0")]
def col(k):
    return [int(r[k]) for r in rows if r.get(k) not in (None, "", "0")]
print(f"soak: exit {sim_rc}, wall {wall} s")
for k in ("cycles", "sim_time_s", "alloc_per_cycle_max", "deadline_misses", "goals_reached", "success", "collisions"):
    print(f"  {k}: {sim.get(k)}")
print(f"  record: {sim.get('record')}, {os.path.getsize(os.path.join(out, 'soak.rec')) if os.path.exists(os.path.join(out, 'soak.rec')) else 0} bytes")
for k in ("controller_rss_kb", "planner_rss_kb"):
    v = col(k)
    if not v:
        print(f"  {k}: no samples")
        continue
    tenth = v[len(v) // 10]
    print(f"  {k}: samples {len(v)}, first {v[0]}, after a tenth {tenth}, last {v[-1]}, max {max(v)}, "
          f"growth after the first tenth {v[-1] - tenth} kB")
print(f"replay: exit {replay_rc}, wall {rwall} s, cycles {rep.get('cycles')}, identical {rep.get('identical')}, "
      f"truncated {rep.get('truncated')}")
EOF
