// SPDX-License-Identifier: MIT
#include "gmf/data/datasets/descriptor_cache.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>

#include "gmf/core/error.hpp"
#include "gmf/core/rng.hpp"
#include "gmf/io/atomic_file.hpp"
#include "gmf/io/npz.hpp"
#include "io/io_test_util.hpp"
#include "test_data.hpp"

namespace gmf::data {
namespace {

namespace fs = std::filesystem;
using gmf::test::throws_with;
using Arrays = std::vector<std::pair<std::string, io::NpyArray>>;

fs::path fixture(const std::string& name) {
    return fs::path(GMF_SOURCE_DIR) / "tests" / "fixtures" / "npz" / name;
}

io::NpyArray f32(std::size_t rows, std::size_t cols, float start = 0.0f, float step = 1.0f) {
    std::vector<float> v(rows * cols);
    for (std::size_t i = 0; i < v.size(); ++i) v[i] = start + step * float(i);
    return io::NpyArray::from_values({rows, cols}, v);
}

// A frame like PointDSC's: M cloud points, N keypoints, N x D unit-length descriptors.
DescriptorFrame random_frame(std::size_t m, std::size_t n, Eigen::Index d, std::uint64_t seed) {
    Rng rng(seed);
    DescriptorFrame f;
    for (std::size_t i = 0; i < m; ++i) {
        f.cloud.points.push_back(rounded_to_float({rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(0, 3)}));
    }
    for (std::size_t i = 0; i < n; ++i) f.keypoints.points.push_back(f.cloud.points[i * m / n]);
    f.features.resize(Eigen::Index(n), d);
    for (Eigen::Index i = 0; i < f.features.size(); ++i) f.features.data()[i] = float(rng.normal());
    f.features.rowwise().normalize();
    return f;
}

// The file PointDSC's misc/cal_fpfh.py would write (np.savez_compressed of points, xyz and
// feature as float32), made by NumPy: tests/fixtures/npz/README.md.
TEST(DescriptorCache, ReadsPointDscFileMadeByNumpy) {
    const fs::path dir = gmf::test::scratch_dir();
    fs::create_directories(dir / "7-scenes-redkitchen");
    fs::copy_file(fixture("cloud_bin_0_fpfh.npz"), dir / "7-scenes-redkitchen" / "cloud_bin_0_fpfh.npz");
    const DescriptorCache cache(dir, DescriptorKind::FPFH);
    EXPECT_EQ(cache.fragments("7-scenes-redkitchen"), (std::vector<int>{0}));
    EXPECT_TRUE(cache.contains("7-scenes-redkitchen", 0));
    EXPECT_FALSE(cache.contains("7-scenes-redkitchen", 1));
    EXPECT_EQ(descriptor_kinds_present(dir, "7-scenes-redkitchen"),
              (std::vector<DescriptorKind>{DescriptorKind::FPFH}));

    const DescriptorFrame f = cache.load("7-scenes-redkitchen", 0);
    // xyz = arange(6, f4).reshape(2, 3) / 10 are the keypoints, one per feature row; points =
    // arange(15, f4).reshape(5, 3) / 10 is the whole fragment.
    ASSERT_EQ(f.keypoints.size(), 2u);
    ASSERT_EQ(f.cloud.size(), 5u);
    for (int i = 0; i < 6; ++i) EXPECT_EQ(f.keypoints.points[std::size_t(i / 3)][i % 3], double(float(i) / 10.0f));
    for (int i = 0; i < 15; ++i) EXPECT_EQ(f.cloud.points[std::size_t(i / 3)][i % 3], double(float(i) / 10.0f));
    ASSERT_EQ(f.features.rows(), 2);
    ASSERT_EQ(f.features.cols(), 33);  // FPFH
    for (int i = 0; i < 66; ++i) EXPECT_EQ(f.features(i / 33, i % 33), float(i));
    EXPECT_EQ(f.path, cache.path("7-scenes-redkitchen", 0));

    // PointDSC's loader divides FPFH rows by (norm + 1e-6).
    const DescriptorCache normalized(dir, DescriptorKind::FPFH, {true});
    const DescriptorFrame g = normalized.load("7-scenes-redkitchen", 0);
    const double norm0 = std::sqrt(32.0 * 33.0 * 65.0 / 6.0);  // sqrt(sum_{i<33} i^2) = 106.96
    EXPECT_NEAR(g.features(0, 32), 32.0 / (norm0 + 1e-6), 1e-6);
    EXPECT_NEAR(g.features.row(1).norm(), 1.0, 1e-6);
}

TEST(DescriptorCache, WriterRoundTripInPointDscLayout) {
    const fs::path dir = gmf::test::scratch_dir();
    const DescriptorCache fcgf(dir, DescriptorKind::FCGF);
    fs::create_directories(dir / "scene");
    std::vector<DescriptorFrame> frames;
    for (int k : {0, 2, 10}) {
        frames.push_back(random_frame(50 + std::size_t(k), 20, 32, std::uint64_t(k)));
        write_descriptor_file(fcgf.path("scene", k), frames.back());
    }
    EXPECT_EQ(fcgf.path("scene", 2), dir / "scene" / "cloud_bin_2_fcgf.npz");
    EXPECT_EQ(fcgf.fragments("scene"), (std::vector<int>{0, 2, 10}));  // numeric, not lexicographic
    EXPECT_EQ(descriptor_kinds_present(dir, "scene"), (std::vector<DescriptorKind>{DescriptorKind::FCGF}));
    for (std::size_t n = 0; n < frames.size(); ++n) {
        const int k = std::vector<int>{0, 2, 10}[n];
        const DescriptorFrame back = fcgf.load("scene", k);
        EXPECT_EQ(back.keypoints.points, frames[n].keypoints.points);  // float32-exact inputs
        EXPECT_EQ(back.cloud.points, frames[n].cloud.points);
        EXPECT_EQ(back.features, frames[n].features);
        EXPECT_NEAR(back.features.row(3).norm(), 1.0, 1e-6);
    }
    // The file holds PointDSC's three arrays, in its order and dtypes.
    const io::NpzArchive z = io::read_npz(fcgf.path("scene", 0));
    EXPECT_EQ(z.keys, (std::vector<std::string>{"points", "xyz", "feature"}));
    EXPECT_EQ(z.at("xyz").dtype, io::NpyDtype::Float32);
    EXPECT_EQ(z.at("feature").shape_string(), "(20, 32)");

    // A frame without a full cloud writes xyz and feature only; both kinds are then listed.
    DescriptorFrame small = random_frame(4, 4, 33, 99);
    small.cloud = {};
    write_descriptor_file(dir / "scene" / "cloud_bin_0_fpfh.npz", small);
    EXPECT_EQ(io::read_npz(dir / "scene" / "cloud_bin_0_fpfh.npz").keys,
              (std::vector<std::string>{"xyz", "feature"}));
    EXPECT_EQ(descriptor_kinds_present(dir, "scene"),
              (std::vector<DescriptorKind>{DescriptorKind::FPFH, DescriptorKind::FCGF}));
    EXPECT_TRUE(descriptor_kinds_present(dir, "no_such_scene").empty());
    EXPECT_TRUE(read_descriptor_file(dir / "scene" / "cloud_bin_0_fpfh.npz").cloud.empty());

    DescriptorFrame broken = small;
    broken.keypoints.points.pop_back();
    EXPECT_THROW(write_descriptor_file(dir / "x.npz", broken), InvalidArgument);
    EXPECT_FALSE(fs::exists(dir / "x.npz"));
}

TEST(DescriptorCache, ValidationErrorsNameTheFile) {
    const fs::path dir = gmf::test::scratch_dir();
    const auto file = [&](const std::string& name, const Arrays& arrays) {
        const fs::path p = dir / name;
        io::write_npz(p, arrays);
        return p;
    };
    const auto expect_format = [](const fs::path& p, const std::vector<std::string>& parts) {
        std::vector<std::string> all = parts;
        all.push_back(p.string());
        EXPECT_TRUE(throws_with<FormatError>([&] { read_descriptor_file(p); }, all));
    };
    expect_format(file("n.npz", {{"xyz", f32(3, 3)}, {"feature", f32(2, 33)}}),
                  {"'xyz' has 3 points but 'feature' has 2 descriptors"});
    expect_format(file("none.npz", {{"xyz", f32(0, 3)}, {"feature", f32(0, 33)}}), {"no descriptors", "(0, 33)"});
    expect_format(file("nofeat.npz", {{"points", f32(2, 3)}, {"xyz", f32(2, 3)}}),
                  {"no array 'feature'", "holds: points, xyz"});
    expect_format(file("nopts.npz", {{"feature", f32(2, 33)}}), {"no array 'xyz'", "holds: feature"});
    expect_format(file("cols.npz", {{"xyz", f32(2, 2)}, {"feature", f32(2, 33)}}),
                  {":xyz.npy", "has 2 columns, expected 3"});
    expect_format(file("flat.npz", {{"xyz", f32(2, 3)}, {"feature", io::NpyArray::from_values({66}, std::vector<float>(66, 1.0f))}}),
                  {":feature.npy", "expected N x D descriptors", "(66,)"});
    io::NpyArray nan_feat = f32(2, 33);
    const float nan = std::numeric_limits<float>::quiet_NaN();
    std::memcpy(nan_feat.data.data() + 4 * 40, &nan, 4);
    expect_format(file("nan.npz", {{"xyz", f32(2, 3)}, {"feature", nan_feat}}), {"descriptor row 1 is not finite"});
    io::NpyArray inf_pts = f32(2, 3);
    const float inf = std::numeric_limits<float>::infinity();
    std::memcpy(inf_pts.data.data() + 4 * 2, &inf, 4);
    expect_format(file("inf.npz", {{"xyz", inf_pts}, {"feature", f32(2, 33)}}), {":xyz.npy", "row 0 is not finite"});
    io::write_file_atomic(dir / "text.npz", "not a zip");
    expect_format(dir / "text.npz", {"not a zip archive"});

    // Only 'points' (no 'xyz'): those are the keypoints when N matches.
    const DescriptorFrame only = read_descriptor_file(file("only.npz", {{"points", f32(2, 3, 1.0f)}, {"feature", f32(2, 4)}}));
    EXPECT_EQ(only.keypoints.points[1], Eigen::Vector3d(4, 5, 6));
    EXPECT_TRUE(only.cloud.empty());
    expect_format(file("onlyn.npz", {{"points", f32(5, 3)}, {"feature", f32(2, 4)}}),
                  {"'points' has 5 points but 'feature' has 2 descriptors"});

    // D must agree across the files of one scene.
    fs::create_directories(dir / "s");
    io::write_npz(dir / "s" / "cloud_bin_0_fpfh.npz", {{"xyz", f32(2, 3)}, {"feature", f32(2, 33)}});
    io::write_npz(dir / "s" / "cloud_bin_1_fpfh.npz", {{"xyz", f32(2, 3)}, {"feature", f32(2, 32)}});
    const DescriptorCache cache(dir, DescriptorKind::FPFH);
    EXPECT_EQ(cache.load("s", 0).features.cols(), 33);
    EXPECT_TRUE(throws_with<FormatError>([&] { cache.load("s", 1); },
                                         {"cloud_bin_1_fpfh.npz", "D = 32", "cloud_bin_0_fpfh.npz", "D = 33"}));
    EXPECT_THROW(cache.load("s", 7), IoError);  // missing file
    EXPECT_THROW(DescriptorCache(dir / "nowhere", DescriptorKind::FCGF), IoError);
    EXPECT_EQ(parse_descriptor_kind("FCGF"), DescriptorKind::FCGF);
    EXPECT_EQ(to_string(DescriptorKind::FPFH), "fpfh");
    EXPECT_THROW(parse_descriptor_kind("shot"), InvalidArgument);
}

// PointDSC's KITTI caches: one file per pair, <root>/<kind>_<split>/drive<d>-pair<t0>_<t1>.npz.
TEST(DescriptorCache, KittiPairRoundTrip) {
    const fs::path root = gmf::test::scratch_dir();
    fs::create_directories(root / "fcgf_test");
    KittiPairCache pair;
    pair.source = random_frame(30, 30, 32, 1);
    pair.target = random_frame(25, 25, 32, 2);
    pair.source.cloud = pair.target.cloud = {};
    pair.T_tgt_src << 0.8, -0.6, 0, 1.25, 0.6, 0.8, 0, -3.5, 0, 0, 1, 0.125, 0, 0, 0, 1;
    for (const char* name : {"drive10-pair0_11.npz", "drive8-pair15_58.npz", "drive8-pair1_20.npz"}) {
        write_kitti_pair_cache(root / "fcgf_test" / name, pair);
    }
    const std::vector<fs::path> files = kitti_pair_caches(root, DescriptorKind::FCGF, "test");
    ASSERT_EQ(files.size(), 3u);
    EXPECT_EQ(files[0].filename(), "drive8-pair1_20.npz");  // (drive, t0, t1) order
    EXPECT_EQ(files[2].filename(), "drive10-pair0_11.npz");
    EXPECT_EQ(io::read_npz(files[1]).keys,
              (std::vector<std::string>{"xyz0", "xyz1", "features0", "features1", "gt_trans"}));
    const KittiPairCache back = read_kitti_pair_cache(files[1]);
    EXPECT_EQ(back.drive, 8);
    EXPECT_EQ(back.t0, 15);
    EXPECT_EQ(back.t1, 58);
    EXPECT_EQ(back.source.keypoints.points, pair.source.keypoints.points);
    EXPECT_EQ(back.target.features, pair.target.features);
    EXPECT_EQ(back.T_tgt_src, pair.T_tgt_src);  // float64, exact
    EXPECT_THROW(kitti_pair_caches(root, DescriptorKind::FPFH, "test"), IoError);

    io::write_npz(root / "bad.npz", {{"xyz0", f32(2, 3)}, {"xyz1", f32(2, 3)}, {"features0", f32(2, 4)},
                                     {"features1", f32(2, 4)}, {"gt_trans", f32(3, 4)}});
    EXPECT_TRUE(throws_with<FormatError>([&] { read_kitti_pair_cache(root / "bad.npz"); },
                                         {"bad.npz:gt_trans.npy", "4 x 4", "(3, 4)"}));
    io::write_npz(root / "bad2.npz", {{"xyz0", f32(2, 3)}, {"xyz1", f32(2, 3)}, {"features0", f32(2, 4)},
                                      {"features1", f32(2, 5)}, {"gt_trans", f32(4, 4)}});
    EXPECT_TRUE(throws_with<FormatError>([&] { read_kitti_pair_cache(root / "bad2.npz"); },
                                         {"bad2.npz", "features0 has D = 4 but features1 has D = 5"}));
}

}  // namespace
}  // namespace gmf::data
