#!/usr/bin/env bash
# ugv_can against demo over many seeds (the same seeds for both): success, collisions and the
# path-length ratio ugv_can/demo (mean, min, max), and ugv_can's bus figures.
# Usage: scripts/ugv_can_vs_demo.sh [SEEDS=20] [FIRST=1]   (build first: cargo build --release -p onboard)
set -euo pipefail
cd "$(dirname "$0")/.."
seeds=${1:-20}
first=${2:-1}
bin=${ONBOARD:-target/release/onboard}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
out="$tmp/results.jsonl"
for ((s = first; s < first + seeds; s++)); do
    for m in demo ugv_can; do
        sed "s/^seed = .*/seed = $s/" "config/missions/$m.toml" > "config/missions/.seed_$m.toml"
        line=$(RUST_LOG=error "$bin" sim "config/missions/.seed_$m.toml" --json 2>/dev/null | tail -n 1 || true)
        rm -f "config/missions/.seed_$m.toml"
        echo "{\"mission\":\"$m\",\"seed\":$s,\"r\":${line:-null}}" >> "$out"
    done
done
python3 - "$out" <<'PY'
import json, sys, statistics as st
rows = [json.loads(l) for l in open(sys.argv[1])]
by = {}
for r in rows:
    by.setdefault(r["seed"], {})[r["mission"]] = r["r"]
ratios, ok = [], {"demo": 0, "ugv_can": 0}
coll = {"demo": 0, "ugv_can": 0}
loads, p99 = [], []
for s, d in sorted(by.items()):
    for m in ok:
        if d.get(m):
            ok[m] += bool(d[m]["success"])
            coll[m] += d[m]["collisions"]
    if d.get("demo") and d.get("ugv_can"):
        ratios.append(d["ugv_can"]["path_length_m"] / d["demo"]["path_length_m"])
        c = d["ugv_can"].get("can") or {}
        loads.append(c.get("bus_load_mean", float("nan")))
        p99.append(c.get("latency_p99_us", float("nan")))
    print(f"seed {s}: demo {d.get('demo', {}).get('path_length_m') if d.get('demo') else None} m, "
          f"ugv_can {d.get('ugv_can', {}).get('path_length_m') if d.get('ugv_can') else None} m")
n = len(by)
print(f"seeds {n}; success demo {ok['demo']}/{n}, ugv_can {ok['ugv_can']}/{n}; collisions demo {coll['demo']}, ugv_can {coll['ugv_can']}")
if ratios:
    print(f"path ratio ugv_can/demo: mean {st.mean(ratios):.4f}, min {min(ratios):.4f}, max {max(ratios):.4f}; "
          f"within 5 %: {sum(abs(r - 1) <= 0.05 for r in ratios)}/{len(ratios)}")
    print(f"ugv_can bus load mean {st.mean(loads)*100:.2f} %, latency p99 max {max(p99):.0f} us")
PY
