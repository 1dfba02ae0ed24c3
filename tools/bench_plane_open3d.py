#!/usr/bin/python3
"""Open3D's RANSAC plane fit on the clouds `wheelsight bench plane --export DIR` wrote.

Usage: tools/bench_plane_open3d.py DIR [--repeats R] [--threads T] [--iterations N] [--probability P] [--json]

Loads DIR/plane_bench.json and DIR/clouds/<index>.npy, runs
open3d.geometry.PointCloud.segment_plane on each cloud with our inlier
threshold, 3-point hypotheses, our iteration budget and our confidence (the
same stopping rule: stop once the chance of a missed all-inlier triple is
below 1 - confidence), times it (median of R fits per frame, cloud already
built: the fit alone) and scores the plane against the same truth (normal
angle error, offset error, on the frames with the floor in view). Prints our
figures, Open3D's and the ratio of the median times.

Needs python3-open3d (`make bench-deps`); never part of `make test`.
"""
import argparse
import json
import math
import os
import sys
import time


def median(values):
    v = sorted(values)
    if not v:
        return None
    n = len(v)
    return v[n // 2] if n % 2 else 0.5 * (v[n // 2 - 1] + v[n // 2])


def percentile(values, q):
    v = sorted(values)
    if not v:
        return None
    pos = q * (len(v) - 1)
    lo = int(math.floor(pos))
    hi = min(lo + 1, len(v) - 1)
    return v[lo] + (v[hi] - v[lo]) * (pos - lo)


def angle_deg(a, b):
    na = math.sqrt(sum(x * x for x in a))
    nb = math.sqrt(sum(x * x for x in b))
    c = abs(sum(x * y for x, y in zip(a, b))) / (na * nb)
    return math.degrees(math.acos(min(1.0, c)))


def fmt(x, digits):
    return "-" if x is None else f"{x:.{digits}f}"


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dir", help="folder written by `wheelsight bench plane --export DIR`")
    parser.add_argument("--repeats", type=int, default=3, help="timed fits per frame, median (default 3)")
    parser.add_argument("--threads", type=int, default=1, help="OpenMP threads for Open3D (default 1)")
    parser.add_argument("--iterations", type=int, default=None,
                        help="iteration budget (default: ours, options.max_iterations)")
    parser.add_argument("--probability", type=float, default=None,
                        help="Open3D's early-stop probability (default: our RANSAC confidence)")
    parser.add_argument("--json", action="store_true", help="print JSON instead of the table")
    args = parser.parse_args()
    if args.repeats < 1:
        sys.exit("error: --repeats: must be at least 1")
    if args.threads < 1:
        sys.exit("error: --threads: must be at least 1")
    os.environ["OMP_NUM_THREADS"] = str(args.threads)  # before Open3D loads its OpenMP runtime
    try:
        import numpy as np
        import open3d as o3d
    except ImportError as e:
        sys.exit(f"error: {e} (install with `make bench-deps`: python3-open3d)")

    manifest_path = os.path.join(args.dir, "plane_bench.json")
    try:
        with open(manifest_path) as f:
            bench = json.load(f)
    except (OSError, ValueError) as e:
        sys.exit(f"error: {manifest_path}: {e}")
    try:
        opts = bench["options"]
        threshold = float(opts["inlier_threshold_m"])
        iterations = args.iterations if args.iterations is not None else int(opts["max_iterations"])
        probability = args.probability if args.probability is not None else float(opts["confidence"])
        frames = bench["frames"]
        ours = bench["summary"]
    except (KeyError, TypeError, ValueError) as e:
        sys.exit(f"error: {manifest_path}: missing or bad field {e}")
    if iterations < 1 or not (0.0 < probability <= 1.0):
        sys.exit("error: --iterations must be >= 1 and --probability in (0, 1]")

    o3d.utility.random.seed(0x5EED) if hasattr(o3d.utility, "random") else None
    ms, angles, offsets = [], [], []
    found_floor = found_without = floor_frames = 0
    per_frame = []
    for fr in frames:
        path = os.path.join(args.dir, fr["cloud"])
        try:
            pts = np.load(path)
        except (OSError, ValueError) as e:
            sys.exit(f"error: {path}: {e}")
        if pts.ndim != 2 or pts.shape[1] != 3:
            sys.exit(f"error: {path}: expected an N x 3 array, got shape {pts.shape}")
        cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts.astype(np.float64)))
        plane = None
        times = []
        for _ in range(args.repeats):
            if len(pts) < 3:
                break
            t0 = time.perf_counter()
            model, inliers = cloud.segment_plane(distance_threshold=threshold, ransac_n=3,
                                                 num_iterations=iterations, probability=probability)
            times.append((time.perf_counter() - t0) * 1000.0)
            plane = (list(model), len(inliers))
        frame_ms = median(times) if times else 0.0
        ms.append(frame_ms)
        row = {"index": fr["index"], "ms": frame_ms, "angle_error_deg": None, "offset_error_m": None}
        floor_frames += bool(fr["floor_in_view"])
        if plane is not None:
            a, b, c, d = plane[0]
            norm = math.sqrt(a * a + b * b + c * c)
            # Orient like ours: n . X + offset = 0 with the camera (origin) on the normal's side.
            s = 1.0 if d >= 0 else -1.0
            n = [s * a / norm, s * b / norm, s * c / norm]
            offset = s * d / norm
            row["plane"] = {"normal_in_cam": n, "offset_m": offset, "inliers": plane[1]}
            if fr["floor_in_view"]:
                found_floor += 1
                row["angle_error_deg"] = angle_deg(n, fr["true_normal_in_cam"])
                row["offset_error_m"] = abs(offset - fr["true_offset_m"])
                angles.append(row["angle_error_deg"])
                offsets.append(row["offset_error_m"])
            else:
                found_without += 1
        per_frame.append(row)

    theirs = {
        "frames": len(frames), "frames_floor_in_view": floor_frames,
        "planes_on_floor_frames": found_floor, "planes_without_floor": found_without,
        "median_ms": median(ms), "p95_ms": percentile(ms, 0.95),
        "angle_error_median_deg": median(angles), "angle_error_max_deg": max(angles) if angles else None,
        "offset_error_median_m": median(offsets), "offset_error_max_m": max(offsets) if offsets else None,
        "share_angle_error_over_5deg": (sum(1 for x in angles if x > 5.0) / len(angles)) if angles else None,
    }
    ratio = (theirs["median_ms"] / ours["median_ms"]) if ours.get("median_ms") else None
    if args.json:
        print(json.dumps({"sequence": bench.get("sequence"), "sensor": bench.get("sensor"),
                          "open3d_version": o3d.__version__, "threads": args.threads, "repeats": args.repeats,
                          "inlier_threshold_m": threshold, "iterations": iterations, "probability": probability,
                          "wheelsight": ours, "open3d": theirs, "open3d_ms_over_wheelsight_ms": ratio,
                          "frames": per_frame}, indent=2))
        return
    print(f"sequence {bench.get('sequence')} ({bench.get('sensor')}), {len(frames)} frames, "
          f"{floor_frames} with floor in view; inlier threshold {threshold} m, up to {iterations} iterations, "
          f"confidence {probability}, {args.threads} thread(s), Open3D {o3d.__version__}")
    print("| fit | median ms | p95 ms | plane on floor frames | plane without floor | "
          "normal error median / max (deg) | offset error median / max (m) |")
    print("|---|---|---|---|---|---|---|")
    for name, s in (("wheelsight RANSAC", ours), ("Open3D segment_plane", theirs)):
        print(f"| {name} | {fmt(s['median_ms'], 3)} | {fmt(s['p95_ms'], 3)} | {s['planes_on_floor_frames']}/"
              f"{s['frames_floor_in_view']} | {s['planes_without_floor']} | {fmt(s['angle_error_median_deg'], 3)} / "
              f"{fmt(s['angle_error_max_deg'], 3)} | {fmt(s['offset_error_median_m'], 4)} / "
              f"{fmt(s['offset_error_max_m'], 4)} |")
    print(f"ratio (Open3D median ms / wheelsight median ms): {fmt(ratio, 2)}")


if __name__ == "__main__":
    main()
