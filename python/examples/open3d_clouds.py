"""certreg with Open3D point clouds: global registration, then certified ICP.

    python python/examples/open3d_clouds.py [SOURCE TARGET]

Open3D reads the clouds (the demo scans by default) and estimates the target's normals; certreg
takes their points as numpy arrays: certreg.align with no initial guess, then certreg.icp from
its pose with the certified step. Needs open3d beside certreg (pip install open3d, or Debian's
python3-open3d).
"""

import pathlib
import sys

import numpy as np
import open3d as o3d

import certreg


def main(argv):
    data = pathlib.Path(__file__).resolve().parents[2] / "data"
    paths = argv[1:3] if len(argv) == 3 else [data / "scene_source.pcd", data / "scene_target.pcd"]
    source = o3d.io.read_point_cloud(str(paths[0]))
    target = o3d.io.read_point_cloud(str(paths[1]))
    source_points, target_points = np.asarray(source.points), np.asarray(target.points)

    found = certreg.align(source_points, target_points, icp_iterations=0)  # no initial guess
    print(found)
    if not found.converged:
        return 1
    target.estimate_normals(o3d.geometry.KDTreeSearchParamKNN(knn=20))
    run = certreg.icp(source_points, target_points, target_normals=np.asarray(target.normals),
                      init=found.T, max_distance=2.0 * found.voxel)
    print(run)
    print("T_target_source =\n", np.array2string(run.T, precision=6, suppress_small=True))
    source.transform(run.T)  # the source, now in the target's frame, for Open3D to show or save
    return 0 if run.final_certificate.certified else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
