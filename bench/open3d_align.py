#!/usr/bin/python3
"""Open3D's global registration on the pairs certreg_align_bench writes (align_pairs/).

Open3D's own pipeline (its global registration tutorial): voxel = diagonal / 40, normals
(radius 2 voxels), FPFH (radius 5 voxels), then RANSAC on feature matches (distance 1.5 voxels,
its tutorial's checkers, 100000 iterations, confidence 0.999) or FGR (distance 0.5 voxel), then
point-to-plane ICP (distance 1.5 voxels) on the downsampled clouds. Success as in
certreg_align_bench: rotation within 2 degrees, translation within 2% of the size (the target's
bounding-box diagonal). Prints, per method, the successes and the median in-process time.

Run with Debian's python3 (python3-open3d): /usr/bin/python3 bench/open3d_align.py [DIR]
"""
import math
import statistics
import sys
import time

import numpy as np
import open3d as o3d

PAIRS = 12
SUCCESS_DEGREES = 2.0
SUCCESS_SIZE_FRACTION = 0.02


def diagonal(cloud):
    box = cloud.get_axis_aligned_bounding_box()
    return float(np.linalg.norm(box.get_max_bound() - box.get_min_bound()))


def prepare(cloud, voxel):
    down = cloud.voxel_down_sample(voxel)
    down.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=2 * voxel, max_nn=30))
    features = o3d.pipelines.registration.compute_fpfh_feature(
        down, o3d.geometry.KDTreeSearchParamHybrid(radius=5 * voxel, max_nn=100))
    return down, features


def ransac(source, target, source_features, target_features, voxel):
    reg = o3d.pipelines.registration
    distance = 1.5 * voxel
    return reg.registration_ransac_based_on_feature_matching(
        source, target, source_features, target_features, True, distance,
        reg.TransformationEstimationPointToPoint(False), 3,
        [reg.CorrespondenceCheckerBasedOnEdgeLength(0.9),
         reg.CorrespondenceCheckerBasedOnDistance(distance)],
        reg.RANSACConvergenceCriteria(100000, 0.999)).transformation


def fgr(source, target, source_features, target_features, voxel):
    reg = o3d.pipelines.registration
    return reg.registration_fgr_based_on_feature_matching(
        source, target, source_features, target_features,
        reg.FastGlobalRegistrationOption(maximum_correspondence_distance=0.5 * voxel)).transformation


def align(method, source, target):
    voxel = max(diagonal(source), diagonal(target)) / 40.0
    source_down, source_features = prepare(source, voxel)
    target_down, target_features = prepare(target, voxel)
    initial = method(source_down, target_down, source_features, target_features, voxel)
    reg = o3d.pipelines.registration
    return reg.registration_icp(source_down, target_down, 1.5 * voxel, initial,
                                reg.TransformationEstimationPointToPlane()).transformation


def success(T, truth, size):
    R = T[:3, :3] @ truth[:3, :3].T
    angle = math.degrees(math.acos(max(-1.0, min(1.0, (np.trace(R) - 1.0) / 2.0))))
    return angle < SUCCESS_DEGREES and np.linalg.norm(T[:3, 3] - truth[:3, 3]) < SUCCESS_SIZE_FRACTION * size


def main():
    folder = sys.argv[1] if len(sys.argv) > 1 else "align_pairs"
    o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)
    for name, method in (("Open3D RANSAC", ransac), ("Open3D FGR", fgr)):
        times, successes = [], 0
        for k in range(PAIRS):
            source = o3d.io.read_point_cloud(f"{folder}/pair{k}_source.pcd")
            target = o3d.io.read_point_cloud(f"{folder}/pair{k}_target.pcd")
            truth = np.loadtxt(f"{folder}/pair{k}_truth.txt")
            start = time.perf_counter()
            T = align(method, source, target)
            times.append(time.perf_counter() - start)
            successes += success(T, truth, diagonal(target))
        print(f"{name}: {successes}/{PAIRS}, median {statistics.median(times):.3f} s")


if __name__ == "__main__":
    main()
