// SPDX-License-Identifier: MIT
// KeypointCache: one FPFH computation per (file, options), shared across evaluate_dataset calls,
// recomputed when the file changes, and a missing file is an error naming it.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <thread>

#include "gmf/core/error.hpp"
#include "gmf/core/rng.hpp"
#include "gmf/io/point_cloud_io.hpp"
#include "gmf/pipeline/keypoint_cache.hpp"
#include "test_data.hpp"

namespace gmf::pipeline {
namespace {

namespace fs = std::filesystem;

// A room corner with a box: three planes and edges, so FPFH has structure to describe.
PointCloud corner_cloud(std::uint64_t seed, double box = 0.3) {
    Rng rng(seed);
    PointCloud c;
    for (int k = 0; k < 6000; ++k) {
        const double a = rng.uniform(0.0, 1.0), b = rng.uniform(0.0, 1.0);
        switch (k % 4) {
            case 0: c.points.emplace_back(a, b, 0.0); break;
            case 1: c.points.emplace_back(a, 0.0, b); break;
            case 2: c.points.emplace_back(0.0, a, b); break;
            default: c.points.emplace_back(0.4 + box * a, 0.4 + box * b, box); break;
        }
    }
    return c;
}

TEST(KeypointCache, ComputesOncePerFileAndOptions) {
    const fs::path dir = test::scratch_dir();
    io::write_point_cloud(dir / "a.ply", corner_cloud(1));
    io::write_point_cloud(dir / "b.ply", corner_cloud(2));
    KeypointCache cache;
    geometry::FPFHOptions o;
    const auto a1 = cache.get(dir / "a.ply", o);
    const auto a2 = cache.get(dir / "./a.ply", o);  // the same file spelled differently
    EXPECT_EQ(a1.get(), a2.get());
    EXPECT_EQ(cache.computed(), 1u);
    EXPECT_GT(a1->cloud.size(), 100u);
    EXPECT_EQ(a1->features.rows(), static_cast<Eigen::Index>(a1->cloud.size()));
    // What a fresh computation gives, bit for bit.
    const auto direct = geometry::fpfh_keypoints(io::read_point_cloud(dir / "a.ply"), o);
    EXPECT_EQ((a1->features - direct.features).cwiseAbs().maxCoeff(), 0.0f);

    cache.get(dir / "b.ply", o);
    geometry::FPFHOptions coarse = o;
    coarse.voxel_size = 0.08;
    const auto a3 = cache.get(dir / "a.ply", coarse);
    EXPECT_LT(a3->cloud.size(), a1->cloud.size());
    EXPECT_EQ(cache.computed(), 3u);
    EXPECT_EQ(cache.size(), 3u);
}

TEST(KeypointCache, RecomputesAChangedFile) {
    const fs::path dir = test::scratch_dir();
    io::write_point_cloud(dir / "a.ply", corner_cloud(1));
    KeypointCache cache;
    const auto before = cache.get(dir / "a.ply", {});
    // A different cloud of another size: size and mtime both change.
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    PointCloud other = corner_cloud(3, 0.2);
    other.points.resize(5000);
    io::write_point_cloud(dir / "a.ply", other);
    const auto after = cache.get(dir / "a.ply", {});
    EXPECT_EQ(cache.computed(), 2u);
    EXPECT_NE(before->cloud.size(), 0u);
    EXPECT_NE(before.get(), after.get());
}

TEST(KeypointCache, MissingFileIsAnErrorNamingIt) {
    KeypointCache cache;
    const fs::path missing = test::scratch_dir() / "nope.ply";
    try {
        cache.get(missing, {});
        FAIL() << "no error";
    } catch (const Error& e) {
        EXPECT_THAT(e.what(), ::testing::HasSubstr("nope.ply"));
    }
    EXPECT_EQ(cache.size(), 0u);
}

}  // namespace
}  // namespace gmf::pipeline
