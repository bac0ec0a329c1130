// SPDX-License-Identifier: MIT
// Registers two scans with gmf's classical pipeline (FPFH -> matches -> RANSAC -> free-space
// verification) and prints the transform that maps the source into the target's frame; with a
// ground-truth pose, its errors.
//   register_pair SRC.ply TGT.ply [GT_T_tgt_src.txt]
#include <cstdio>
#include <exception>

#include "gmf/evaluation.hpp"
#include "gmf/io.hpp"
#include "gmf/pipeline.hpp"

int main(int argc, char** argv) try {
    if (argc < 3) return std::fprintf(stderr, "usage: %s SRC TGT [GT]\n", argv[0]), 2;
    const gmf::PointCloud src = gmf::io::read_point_cloud(argv[1]);
    const gmf::PointCloud tgt = gmf::io::read_point_cloud(argv[2]);

    gmf::pipeline::RegisterOptions options;  // 5 cm voxel, FPFH, RANSAC-50k at 10 cm, seed 0
    options.match.mutual = true;             // mutual matches, as `gmf register` for RGB-D scans
    options.free_space.enabled = true;       // and its free-space verification (docs/sc2pcr.md)
    const auto r = gmf::pipeline::register_clouds(src, tgt, options);

    const Eigen::Matrix4d& T = r.result.T_tgt_src;
    std::printf("correspondences %zu inliers %zu valid %d\n", r.correspondences.size(),
                r.result.num_inliers, int(r.result.valid));
    for (int i = 0; i < 4; ++i)
        std::printf("T %.17g %.17g %.17g %.17g\n", T(i, 0), T(i, 1), T(i, 2), T(i, 3));
    if (argc > 3) {
        const Eigen::Matrix4d gt = gmf::io::read_pose(argv[3]);
        const double re = gmf::evaluation::rotation_error_deg(T.topLeftCorner<3, 3>(),
                                                              gt.topLeftCorner<3, 3>());
        const double te = gmf::evaluation::translation_error_m(T.topRightCorner<3, 1>(),
                                                               gt.topRightCorner<3, 1>());
        std::printf("RE_deg %.3f TE_cm %.2f\n", re, 100.0 * te);
    }
    return r.result.valid ? 0 : 1;
} catch (const std::exception& e) {
    std::fprintf(stderr, "register_pair: %s\n", e.what());
    return 2;
}
