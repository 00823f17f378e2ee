#!/usr/bin/env python3
"""Compares two directories of mission JSON reports field by field (wall times, timing
statistics, planning times and file paths skipped: they are not figures of the mission).

    scripts/compare_figures.py BEFORE_DIR AFTER_DIR

Prints one row a mission: fields compared, fields equal, fields that differ and the largest
relative difference among the numeric ones, then every differing field."""
import json, math, os, sys

SKIP = ('wall_time', 'stats.', 'planning_time', 'rss_log', 'pictures', 'radio_task_us', 'record')


def last_json(path):
    lines = [l for l in open(path).read().splitlines() if l.strip().startswith('{')]
    return json.loads(lines[-1]) if lines else None


def flat(d, p=''):
    out = {}
    if isinstance(d, dict):
        for k, v in d.items():
            out.update(flat(v, f'{p}.{k}' if p else k))
    elif isinstance(d, list):
        for i, v in enumerate(d):
            out.update(flat(v, f'{p}[{i}]'))
    else:
        out[p] = d
    return out


def main(before, after):
    rows, details = [], []
    for name in sorted(os.listdir(before)):
        if not name.endswith('.json') or not os.path.exists(os.path.join(after, name)):
            continue
        a, b = last_json(os.path.join(before, name)), last_json(os.path.join(after, name))
        if a is None or b is None:
            rows.append((name[:-5], 0, 0, 0, 'no report'))
            continue
        fa, fb = flat(a), flat(b)
        keys = [k for k in sorted(set(fa) | set(fb)) if not any(s in k for s in SKIP)]
        differ, worst, new = [], 0.0, 0
        for k in keys:
            x, y = fa.get(k), fb.get(k)
            if x == y:
                continue
            if k not in fa:
                new += 1
                details.append(f'  {name[:-5]}: new field {k} = {y}')
                continue
            differ.append(k)
            if isinstance(x, (int, float)) and isinstance(y, (int, float)) and not isinstance(x, bool):
                scale = max(abs(x), abs(y), 1e-300)
                worst = max(worst, abs(x - y) / scale)
            else:
                worst = math.inf
            details.append(f'  {name[:-5]}: {k}: {x} -> {y}')
        rows.append((name[:-5], len(keys) - new, len(keys) - new - len(differ), new,
                     'identical' if not differ else f'{len(differ)} differ, max rel {worst:.1e}'))
    print(f'{"mission":<20} {"fields":>7} {"equal":>7} {"new":>5}  result')
    for r in rows:
        print(f'{r[0]:<20} {r[1]:>7} {r[2]:>7} {r[3]:>5}  {r[4]}')
    for d in details:
        print(d)


if __name__ == '__main__':
    main(sys.argv[1], sys.argv[2])
