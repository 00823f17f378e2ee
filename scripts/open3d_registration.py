#!/usr/bin/env python3
"""Open3D's global registration against `onboard register` on the same clouds.

The issue's anchor beyond the reference: Open3D's FPFH + RANSAC pipeline (and FGR), refined by
point-to-plane ICP, on the registration problems `register_export` writes (sub-map and UAV
target PLY files with their truth), scored by annex F's errors (e_t at the sub-map's centroid,
e_r the angle of the rotation error) against the same bounds. The same pairs go through
`onboard register --json` with the named method, so both are timed and scored in one run.

    cargo run --release -p missions --example register_export -- \
        config/missions/register_outdoor.toml basic 10 20 /tmp/pairs
    pip install open3d   # 0.19 or later
    python3 scripts/open3d_registration.py /tmp/pairs --onboard target/release/onboard \
        --method fpfh --json

Open3D's parameters follow annex F where it gives them (0.2 m voxels, a 2 m feature radius) and
Open3D's tutorial otherwise (RANSAC: 4 correspondences, edge length 0.9, distance 1.5 voxels of
the threshold below, 100 000 iterations at 0.999; ICP within 1 m).
"""

import argparse
import json
import math
import subprocess
import sys
import time

import numpy as np


def errors(estimate, truth, centroid):
    """Annex F eqs. 2-3: the translation error at the centroid, m, and the rotation error, deg."""
    c = np.append(np.asarray(centroid, dtype=float), 1.0)
    e_t = float(np.linalg.norm((estimate @ c)[:3] - (truth @ c)[:3]))
    r = estimate[:3, :3].T @ truth[:3, :3]
    cos = max(-1.0, min(1.0, (np.trace(r) - 1.0) / 2.0))
    return e_t, math.degrees(math.acos(cos))


def open3d_register(o3d, source_path, target_path, fgr, seed):
    reg = o3d.pipelines.registration
    voxel, feature_radius, normal_radius = 0.2, 2.0, 0.6
    # Timed from the clouds in memory, as `onboard register`'s time_ms.total is.
    raw = [o3d.io.read_point_cloud(str(path)) for path in (source_path, target_path)]
    start = time.perf_counter()
    clouds = []
    for pcd in raw:
        pcd = pcd.voxel_down_sample(voxel)
        pcd.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=normal_radius, max_nn=30))
        pcd.orient_normals_to_align_with_direction([0.0, 0.0, 1.0])
        feature = reg.compute_fpfh_feature(
            pcd, o3d.geometry.KDTreeSearchParamHybrid(radius=feature_radius, max_nn=100)
        )
        clouds.append((pcd, feature))
    (src, src_f), (dst, dst_f) = clouds
    distance = 1.0
    if fgr:
        result = reg.registration_fgr_based_on_feature_matching(
            src, dst, src_f, dst_f,
            reg.FastGlobalRegistrationOption(maximum_correspondence_distance=distance),
        )
    else:
        o3d.utility.random.seed(seed)
        result = reg.registration_ransac_based_on_feature_matching(
            src, dst, src_f, dst_f, True, distance,
            reg.TransformationEstimationPointToPoint(False), 4,
            [
                reg.CorrespondenceCheckerBasedOnEdgeLength(0.9),
                reg.CorrespondenceCheckerBasedOnDistance(distance),
            ],
            reg.RANSACConvergenceCriteria(100000, 0.999),
        )
    refined = reg.registration_icp(
        src, dst, 1.0, result.transformation, reg.TransformationEstimationPointToPlane()
    )
    return np.asarray(refined.transformation), (time.perf_counter() - start) * 1e3


def onboard_register(binary, method, source_path, target_path):
    start = time.perf_counter()
    out = subprocess.run(
        [binary, "register", "--source", str(source_path), "--target", str(target_path),
         "--method", method, "--json"],
        capture_output=True, text=True, check=False,
    )
    wall = (time.perf_counter() - start) * 1e3
    if out.returncode != 0:
        return None, wall, out.stderr.strip().splitlines()[-1] if out.stderr else "failed"
    r = json.loads(out.stdout.strip().splitlines()[-1])
    return np.asarray(r["transform"], dtype=float), r["time_ms"]["total"], None


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("pairs", help="the folder register_export wrote")
    ap.add_argument("--onboard", default="target/release/onboard")
    ap.add_argument("--method", default="fpfh", help="onboard register's realization")
    ap.add_argument("--fgr", action="store_true", help="Open3D's FGR instead of RANSAC")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    try:
        import open3d as o3d
    except ImportError as e:
        sys.exit(f"open3d is not installed ({e}): pip install open3d")
    with open(f"{args.pairs}/pairs.json") as f:
        doc = json.load(f)
    max_t, max_r = doc["bounds"]
    rows = []
    for p in doc["pairs"]:
        truth = np.asarray(p["truth"], dtype=float)
        row = {"seed": p["seed"], "setup": p["setup"], "scans": p["scans"]}
        t, ms = open3d_register(o3d, p["source"], p["target"], args.fgr, p["seed"])
        e_t, e_r = errors(t, truth, p["centroid"])
        row["open3d"] = {"e_t_m": e_t, "e_r_deg": e_r, "ms": ms,
                         "success": e_t <= max_t and e_r <= max_r}
        t, ms, err = onboard_register(args.onboard, args.method, p["source"], p["target"])
        if t is None:
            row["onboard"] = {"error": err, "ms": ms, "success": False}
        else:
            e_t, e_r = errors(t, truth, p["centroid"])
            row["onboard"] = {"e_t_m": e_t, "e_r_deg": e_r, "ms": ms,
                              "success": e_t <= max_t and e_r <= max_r}
        rows.append(row)
        # Progress on stderr, so a long run shows where it is and --json keeps stdout clean.
        print(f"seed {p['seed']}: open3d {row['open3d']}, onboard {row['onboard']}",
              file=sys.stderr, flush=True)

    def summary(key):
        ok = sum(r[key]["success"] for r in rows)
        times = [r[key]["ms"] for r in rows]
        return {"successes": ok, "pairs": len(rows),
                "mean_ms": sum(times) / max(len(times), 1)}

    report = {
        "mission": doc["mission"], "site": doc["site"],
        "open3d": {"version": o3d.__version__, "estimator": "fgr" if args.fgr else "ransac",
                   **summary("open3d")},
        "onboard": {"method": args.method, **summary("onboard")},
        "rows": rows,
    }
    if args.json:
        # The last line: Open3D's C++ writes its warnings to stdout too.
        print(json.dumps(report))
    else:
        for k in ("open3d", "onboard"):
            s = report[k]
            print(f"{k}: {s['successes']} of {s['pairs']} within {max_t} m and {max_r}°, "
                  f"mean {s['mean_ms']:.0f} ms")


if __name__ == "__main__":
    main()
