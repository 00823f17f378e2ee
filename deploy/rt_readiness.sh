#!/usr/bin/env bash
# Reports how ready this computer is to run the onboard controller's loop in real time: the
# kernel (PREEMPT_RT), isolated CPUs, frequency governors, the PM QoS device, the limits a
# service gets, and cyclictest's wake-up latency on the isolated CPU. Each check prints one line
# (ok / WARN), then one JSON object with the findings; exit status 0 if every check is ok, 1
# otherwise. Reads only; cyclictest runs only with --cyclictest SECONDS (as root).
#
#   deploy/rt_readiness.sh                 # the checks
#   deploy/rt_readiness.sh --cyclictest 30 # and 30 s of cyclictest on the isolated CPU
set -u
seconds=0
if [ "${1:-}" = "--cyclictest" ]; then
    seconds="${2:-}"
    if ! [[ "$seconds" =~ ^[0-9]+$ ]] || [ "$seconds" -lt 1 ]; then
        echo "usage: $0 [--cyclictest SECONDS]" >&2
        exit 2
    fi
elif [ $# -gt 0 ]; then
    echo "usage: $0 [--cyclictest SECONDS]" >&2
    exit 2
fi
sys="${RT_READINESS_SYS:-/sys}"
proc="${RT_READINESS_PROC:-/proc}"
all_ok=1
report() { # ok|warn name detail
    if [ "$1" = ok ]; then echo "ok    $2: $3"; else echo "WARN  $2: $3"; all_ok=0; fi
}

kernel="$(uname -r) $(uname -v)"
if [ "$(cat "$sys/kernel/realtime" 2>/dev/null)" = 1 ] || [[ "$kernel" == *PREEMPT_RT* ]]; then
    rt=true; report ok kernel "PREEMPT_RT ($kernel)"
else
    rt=false; report warn kernel "not PREEMPT_RT ($kernel): wake-up latency is unbounded"
fi

isolated="$(cat "$sys/devices/system/cpu/isolated" 2>/dev/null)"
if [ -n "$isolated" ]; then
    report ok isolated_cpus "$isolated"
else
    report warn isolated_cpus "none (boot with isolcpus=1 nohz_full=1 for the loop's CPU)"
fi

governors="$(cat "$sys"/devices/system/cpu/cpu*/cpufreq/scaling_governor 2>/dev/null | sort | uniq -c | awk '{printf "%s%s x%s", (NR>1?", ":""), $2, $1}')"
if [ -z "$governors" ]; then
    report ok governor "no cpufreq (fixed frequency)"
elif [[ "$governors" == *performance* ]] && ! [[ "$governors" =~ (powersave|ondemand|schedutil|conservative) ]]; then
    report ok governor "$governors"
else
    report warn governor "$governors (set performance: frequency changes add latency)"
fi

if [ -e /dev/cpu_dma_latency ]; then
    report ok pm_qos "/dev/cpu_dma_latency present (the loop holds it at 0 µs; the service user needs write access, a udev rule)"
    pm=true
else
    report warn pm_qos "/dev/cpu_dma_latency missing: deep idle states add wake-up latency"
    pm=false
fi

rtprio="$(ulimit -r 2>/dev/null)"
memlock="$(ulimit -l 2>/dev/null)"
if [ "$(id -u)" = 0 ] || { [ "$rtprio" != 0 ] && [ "$memlock" = unlimited ]; }; then
    report ok limits "RLIMIT_RTPRIO $rtprio, RLIMIT_MEMLOCK $memlock (the unit grants 80 and infinity)"
else
    report warn limits "RLIMIT_RTPRIO $rtprio, RLIMIT_MEMLOCK $memlock here (the unit grants 80 and infinity)"
fi

latency_json=null
if [ "$seconds" -gt 0 ]; then
    cpu="${isolated%%[,-]*}"
    cpu="${cpu:-0}"
    if ! command -v cyclictest >/dev/null; then
        report warn cyclictest "not installed (Debian: rt-tests)"
    elif [ "$(id -u)" != 0 ]; then
        report warn cyclictest "needs root"
    else
        loops=$((seconds * 1000))
        out="$(cyclictest -q -m -p 80 -i 1000 -l "$loops" -a "$cpu" -t 1 -h 1000 2>&1)"
        # cyclictest prints zero-padded numbers: taken as decimals (+0). The histogram's
        # lines are "latency count"; its overflows (over 1000 µs) count above every bin.
        max="$(echo "$out" | awk '/# Max Latencies/ {print $4 + 0}')"
        avg="$(echo "$out" | awk '/# Avg Latencies/ {print $4 + 0}')"
        p99="$(echo "$out" | awk '/^[0-9]+ [0-9]+$/ {c[$1 + 0] = $2 + 0; n += $2} /# Histogram Overflows/ {n += $4} END {t = 0; for (i = 0; i <= 1000; i++) {t += c[i]; if (n > 0 && t >= 0.99 * n) {print i; exit}} print "null"}')"
        if [ -n "$max" ]; then
            latency_json="{\"cpu\": $cpu, \"seconds\": $seconds, \"avg_us\": ${avg:-null}, \"p99_us\": ${p99:-null}, \"max_us\": $max}"
            if [ "$max" -le 100 ]; then
                report ok cyclictest "CPU $cpu, ${seconds} s: avg ${avg} µs, p99 ${p99} µs, max ${max} µs"
            else
                report warn cyclictest "CPU $cpu, ${seconds} s: avg ${avg} µs, p99 ${p99} µs, max ${max} µs (over 100 µs)"
            fi
        else
            report warn cyclictest "no result: $out"
        fi
    fi
fi

esc() { printf '%s' "$1" | sed 's/\\/\\\\/g; s/"/\\"/g'; }
echo "{\"preempt_rt\": $rt, \"kernel\": \"$(esc "$kernel")\", \"isolated_cpus\": \"$(esc "$isolated")\", \"governors\": \"$(esc "$governors")\", \"pm_qos\": $pm, \"rtprio\": \"$(esc "$rtprio")\", \"memlock\": \"$(esc "$memlock")\", \"cyclictest\": $latency_json, \"ready\": $([ $all_ok = 1 ] && echo true || echo false)}"
[ $all_ok = 1 ]
