// SPDX-License-Identifier: MIT
// Small, fast data for the training tests: prepared pairs with a known transform and inlier ratio
// (no FPFH), and a two-scene fragment dataset in the `gmf synth` layout for the data path.
#pragma once

#include <Eigen/Geometry>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "gmf/core/point_cloud.hpp"
#include "gmf/core/rng.hpp"
#include "gmf/io/image.hpp"
#include "gmf/io/point_cloud_io.hpp"
#include "gmf/io/threedmatch.hpp"
#include "gmf/pipeline/learned_estimator.hpp"
#include "gmf/training/pair_cache.hpp"
#include "gmf/training/trainer.hpp"

namespace gmf::training::fixtures {

inline Eigen::Matrix4d rigid(double angle, const Eigen::Vector3d& axis, const Eigen::Vector3d& t) {
    Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
    T.topLeftCorner<3, 3>() = Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
    T.topRightCorner<3, 1>() = t;
    return T;
}

// The pairs as the batch makers take them: one pointer each, in order.
inline std::vector<const PairSample*> pointers_to(const std::vector<PairSample>& pairs) {
    std::vector<const PairSample*> out;
    out.reserve(pairs.size());
    for (const auto& p : pairs) out.push_back(&p);
    return out;
}

// `count` pairs of n correspondences each: a fraction `inliers` is exact (q = T p + 2 mm noise),
// the rest random in the target's box. Scenes are named "fixture-<k % 2>".
inline std::vector<PairSample> synthetic_pairs(int count, int n, double inliers,
                                               std::uint64_t seed) {
    Rng rng(seed);
    std::vector<PairSample> out;
    for (int k = 0; k < count; ++k) {
        PairSample s;
        s.scene = "fixture-" + std::to_string(k % 2);
        s.i = 2 * k;
        s.j = 2 * k + 1;
        s.T_gt = rigid(rng.uniform(0.1, 0.8), {rng.normal(), rng.normal(), rng.normal()},
                       {rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1)});
        const Eigen::Matrix3d R = s.T_gt.topLeftCorner<3, 3>();
        const Eigen::Vector3d t = s.T_gt.topRightCorner<3, 1>();
        for (int i = 0; i < n; ++i) {
            const Eigen::Vector3d p(rng.uniform(0, 2), rng.uniform(0, 2), rng.uniform(0, 1));
            Eigen::Vector3d q;
            if (rng.uniform() < inliers) {
                q = R * p + t + 0.002 * Eigen::Vector3d(rng.normal(), rng.normal(), rng.normal());
            } else {
                q = R * Eigen::Vector3d(rng.uniform(0, 2), rng.uniform(0, 2), rng.uniform(0, 1)) + t;
            }
            s.correspondences.src.push_back(p);
            s.correspondences.tgt.push_back(q);
        }
        out.push_back(std::move(s));
    }
    return out;
}

// Options for a network small enough to train in well under a second per epoch.
inline TrainOptions tiny_options(const std::string& model, const std::filesystem::path& out) {
    TrainOptions o = TrainOptions::for_model(model);
    o.out = out;
    o.backbone.num_layers = 2;
    o.backbone.num_channels = 16;
    o.epochs = 2;
    o.batch_size = 4;
    o.num_correspondences = 64;
    o.steps_per_epoch = 3;
    o.learning_rate = 1e-2;
    o.val_correspondences = 64;
    o.threads = 1;
    o.progress = false;
    return o;
}

// A scene-like cloud: floor, two walls and a box, on a `spacing` grid, within ~1.2 m.
inline PointCloud corner_cloud(double spacing) {
    PointCloud c;
    const int m = static_cast<int>(1.2 / spacing);
    for (int a = 0; a < m; ++a) {
        for (int b = 0; b < m; ++b) {
            const double u = a * spacing, v = b * spacing;
            c.points.emplace_back(u, v, 0.0);          // floor
            c.points.emplace_back(u, 0.0, v * 0.8);    // wall y = 0
            c.points.emplace_back(0.0, u, v * 0.8);    // wall x = 0
            if (u > 0.5 && u < 0.8 && v > 0.4 && v < 0.9) {
                c.points.emplace_back(u, v, 0.35);  // box top
            }
            if (u > 0.5 && u < 0.8 && v < 0.35 / 0.8 * 1.0 && v * 0.8 < 0.35) {
                c.points.emplace_back(u, 0.4, v * 0.8);  // box side
            }
        }
    }
    return c;
}

// ROOT/dataset.json + ROOT/<split>/{fragments,benchmarks/3DMatch}/<scene>/ for each split, one
// pair per scene: fragment 0 = corner_cloud, fragment 1 = it seen from another pose.
inline void write_fragment_dataset(const std::filesystem::path& root,
                                   const std::vector<std::string>& splits) {
    namespace fs = std::filesystem;
    fs::create_directories(root);
    std::ofstream(root / "dataset.json") << "{\"format\": \"gmf-synth\"}\n";
    const PointCloud base = corner_cloud(0.025);
    for (size_t k = 0; k < splits.size(); ++k) {
        const std::string scene = "tiny-" + std::to_string(k);
        const fs::path frag = root / splits[k] / "fragments" / scene;
        const fs::path bench = root / splits[k] / "benchmarks" / "3DMatch" / scene;
        fs::create_directories(frag);
        fs::create_directories(bench);
        const Eigen::Matrix4d T = rigid(0.3 + 0.1 * static_cast<double>(k), {0.2, 0.3, 1.0},
                                        {0.3, -0.2, 0.1});
        PointCloud moved;  // fragment 1: p_0 = T p_1
        const Eigen::Matrix4d inv = T.inverse();
        for (const auto& p : base.points) {
            moved.points.push_back(inv.topLeftCorner<3, 3>() * p + inv.topRightCorner<3, 1>());
        }
        io::write_point_cloud(frag / "cloud_bin_0.ply", base);
        io::write_point_cloud(frag / "cloud_bin_1.ply", moved);
        io::GtLogEntry e;
        e.i = 0;
        e.j = 1;
        e.n = 2;
        e.T = T;
        io::write_gt_log(bench / "gt.log", {e});
    }
}

// A view per fragment of write_fragment_dataset's splits: cloud_bin_<k>.color.png beside the
// cloud, a 64x48 pattern that differs between the two fragments (GMF needs both views of a pair).
inline void write_fragment_views(const std::filesystem::path& root,
                                 const std::vector<std::string>& splits) {
    namespace fs = std::filesystem;
    for (const auto& split : splits) {
        for (const auto& scene : fs::directory_iterator(root / split / "fragments")) {
            for (int k = 0; k < 2; ++k) {
                ColorImage im;
                im.width = 64;
                im.height = 48;
                im.data.resize(64 * 48 * 3);
                for (std::size_t v = 0; v < im.data.size(); ++v) {
                    im.data[v] = static_cast<std::uint8_t>((v * (7 + 5 * k)) % 251);
                }
                io::write_png(scene.path() / ("cloud_bin_" + std::to_string(k) + ".color.png"), im);
            }
        }
    }
}

// 3DMatch's intrinsics (640×480, f = 585) as camera-intrinsics.txt in every scene of
// write_fragment_dataset's splits: what the models that read pixels need to project end points.
inline void write_fragment_intrinsics(const std::filesystem::path& root,
                                      const std::vector<std::string>& splits) {
    namespace fs = std::filesystem;
    for (const auto& split : splits) {
        for (const auto& scene : fs::directory_iterator(root / split / "fragments")) {
            std::ofstream(scene.path() / "camera-intrinsics.txt") << "585 0 320\n0 585 240\n0 0 1\n";
        }
    }
}

// The estimator of a checkpoint as it was trained, on one thread, with the pure selection unless
// `safeguard`.
inline estimators::CorrespondenceEstimator checkpoint_estimator(const std::string& model,
                                                                const std::filesystem::path& weights) {
    pipeline::LearnedEstimatorOptions o;
    o.model = model;
    o.weights = weights;
    o.threads = 1;
    return pipeline::make_learned_estimator(o);
}

// A pair's two views as read from its files, without cameras.
inline PairViews pair_views(const PairSample& pair) {
    PairViews views;
    views.src_image = io::read_color_image(pair.src_image);
    views.tgt_image = io::read_color_image(pair.tgt_image);
    return views;
}

}  // namespace gmf::training::fixtures
