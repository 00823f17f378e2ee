"""Prints the loop's and cyclictest's wake-up latency side by side (scripts/timing_vs_cyclictest.sh)."""
import json
import sys

out, rounds, rate, secs, uptime = sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4], sys.argv[5]


def cyclictest_quantiles(path):
    counts = []
    for line in open(path):
        if line.startswith("#") or not line.strip():
            continue
        us, n = line.split()[:2]
        counts.append((int(us), int(n)))
    total = sum(n for _, n in counts)
    qs = {}
    for name, q in (("p50", 0.5), ("p99", 0.99), ("p999", 0.999)):
        rank, seen = q * total, 0
        for us, n in counts:
            seen += n
            if seen >= rank:
                qs[name] = float(us)
                break
    qs["max"] = float(max(us for us, n in counts if n > 0))
    return qs, total


print(f"{rate} Hz, {secs} s per run, SCHED_FIFO 80 + mlockall + PM QoS 0 us; {uptime.strip()}")
print(f"{'round':>5} {'':>10} {'p50 us':>8} {'p99 us':>8} {'p99.9 us':>9} {'max us':>9} {'samples':>8}")
ratios = []
for r in range(1, rounds + 1):
    ct, n = cyclictest_quantiles(f"{out}/cyclictest_{r}.hist")
    ob = json.load(open(f"{out}/onboard_{r}.json"))
    j = ob["jitter_us"]
    print(f"{r:>5} {'cyclictest':>10} {ct['p50']:>8.1f} {ct['p99']:>8.1f} {ct['p999']:>9.1f} {ct['max']:>9.1f} {n:>8}")
    print(f"{'':>5} {'loop':>10} {j['p50']:>8.1f} {j['p99']:>8.1f} {j['p999']:>9.1f} {j['max']:>9.1f} {ob['cycles']:>8}")
    ratio = j["p99"] / max(ct["p99"], 1.0)
    ratios.append(ratio)
    print(f"{'':>5} {'p99 ratio':>10} {ratio:>8.2f}   (loop compute p50 {ob['compute_us']['p50']:.1f} us, "
          f"p99 {ob['compute_us']['p99']:.1f} us; {ob['deadline_misses']} deadline misses; "
          f"refused: {', '.join(ob['realtime_refused']) or 'none'})")
ratios.sort()
mid = len(ratios) // 2
median = ratios[mid] if len(ratios) % 2 else (ratios[mid - 1] + ratios[mid]) / 2
print(f"p99 ratio loop / cyclictest over {rounds} rounds: median {median:.2f}, "
      f"best {ratios[0]:.2f}, worst {ratios[-1]:.2f} (target: within 1.5)")
