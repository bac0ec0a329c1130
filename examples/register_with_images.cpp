// SPDX-License-Identifier: MIT
// Registers two RGB-D fragments with a learned outlier rejection that also looks at each
// fragment's colour image (GMF-PointDSC), and prints the transform that maps the source into the
// target's frame. The weights are a file the user points to, e.g. the shipped
// share/gmf/models/pointdsc+gmf.pt.
//   register_with_images SRC.ply TGT.ply SRC.png TGT.png WEIGHTS.pt
#include <cstdio>
#include <exception>

#include "gmf/io.hpp"
#include "gmf/pipeline.hpp"
#include "gmf/training.hpp"

int main(int argc, char** argv) try {
    if (argc < 6) {
        std::fprintf(stderr, "usage: %s SRC TGT SRC_IMG TGT_IMG WEIGHTS\n", argv[0]);
        return 2;
    }
    gmf::PairViews views;
    views.src_image = gmf::io::read_color_image(argv[3]);
    views.tgt_image = gmf::io::read_color_image(argv[4]);

    gmf::pipeline::LearnedEstimatorOptions learned;
    learned.model = "pointdsc";
    learned.weights = argv[5];  // a checkpoint says whether it fuses images (GMF)
    gmf::pipeline::RegisterOptions options;
    options.method = learned.model;
    options.match.mutual = true;  // mutual matches, as `gmf register` for RGB-D scans
    options.free_space.enabled = true;  // and its free-space verification (docs/sc2pcr.md)
    options.estimator = gmf::pipeline::make_learned_estimator(learned);

    const auto r = gmf::pipeline::register_clouds(gmf::io::read_point_cloud(argv[1]),
                                                  gmf::io::read_point_cloud(argv[2]), options,
                                                  views);
    const Eigen::Matrix4d& T = r.result.T_tgt_src;
    std::printf("correspondences %zu inliers %zu valid %d selected %s\n",
                r.correspondences.size(), r.result.num_inliers, int(r.result.valid),
                r.result.selected.c_str());
    for (int i = 0; i < 4; ++i)
        std::printf("T %.17g %.17g %.17g %.17g\n", T(i, 0), T(i, 1), T(i, 2), T(i, 3));
    return r.result.valid ? 0 : 1;
} catch (const std::exception& e) {
    std::fprintf(stderr, "register_with_images: %s\n", e.what());
    return 2;
}
