// SPDX-License-Identifier: MIT
// The builder on the real redkitchen frames 0, 25, 300, 325, 350 and 375 (SOURCES.md §1), checked
// against the official 3DMatch fragments and benchmarks of 7-scenes-redkitchen (§3). A test scene:
// reading and building only.
#include "gmf/data/datasets/rgbd_fragments.hpp"

#include <gtest/gtest.h>

#include <Eigen/LU>  // inverse
#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>

#include "gmf/core/error.hpp"
#include "gmf/data/datasets/fragment_dataset.hpp"
#include "gmf/geometry/camera.hpp"
#include "gmf/geometry/kdtree.hpp"
#include "gmf/io/atomic_file.hpp"
#include "gmf/io/image.hpp"
#include "gmf/io/point_cloud_io.hpp"
#include "gmf/io/rgbd.hpp"
#include "gmf/io/threedmatch.hpp"
#include "estimators/test_scene.hpp"
#include "io/io_test_util.hpp"
#include "test_data.hpp"

namespace fs = std::filesystem;

namespace gmf::data {
namespace {

using gmf::test::throws_with;

const char* kFrames = "3dmatch_rgbd_7scenes_redkitchen/rgbd-frames";
const char* kOfficial = "3dmatch_fragments_redkitchen";
const int kFrameIds[] = {0, 25, 300, 325, 350, 375};

// SCENE/camera-intrinsics.txt and SCENE/seq-01/ with links to the real frames.
fs::path link_scene(const fs::path& root,
                    const std::vector<int>& ids = {0, 25, 300, 325, 350, 375}) {
    const fs::path src = gmf::test::real_data(kFrames);
    const fs::path scene = root / "7-scenes-redkitchen";
    fs::create_directories(scene / "seq-01");
    fs::create_symlink(src / "camera-intrinsics.txt", scene / "camera-intrinsics.txt");
    for (int id : ids) {
        for (const char* suffix : {".color.jpg", ".depth.png", ".pose.txt"}) {
            const std::string name = io::frame_stem(id) + suffix;
            fs::create_symlink(src / name, scene / "seq-01" / name);
        }
    }
    return scene;
}

RgbdFragmentOptions quiet() {
    RgbdFragmentOptions o;
    o.progress = false;
    return o;
}

// One build, shared by the tests that only read it: 3DMatch's settings but a 1 cm voxel (5 voxels
// truncation, as 3DMatch's 0.006/0.03), 3x fewer points and CPU time than 6 mm. At 6 mm the
// numbers below were: median NN 4.3 / 4.7 mm to the MAC clouds 0 / 7, 10.9 / 11.7 mm to the
// GeoTransformer clouds 0 / 6; overlaps (0,6) 0.344, (0,7) 0.2998, (6,7) 0.814.
RgbdFragmentOptions shared_options() {
    RgbdFragmentOptions o = quiet();
    o.voxel_size = 0.01;
    o.sdf_trunc = 0.05;
    return o;
}

struct Built {
    fs::path scene, out;
    RgbdFragmentsResult result;
    double seconds = 0.0;
};
const Built& built() {
    static const Built b = [] {
        Built x;
        const fs::path root = gmf::test::scratch_dir();
        x.scene = link_scene(root);
        x.out = root / "out";
        const auto t0 = std::chrono::steady_clock::now();
        x.result = build_fragments(x.scene, x.out, shared_options());
        x.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        return x;
    }();
    return b;
}

std::map<std::pair<int, int>, Eigen::Matrix4d> official_log(const std::string& bench) {
    std::map<std::pair<int, int>, Eigen::Matrix4d> out;
    for (const auto& e :
         io::read_gt_log(gmf::test::real_data(kOfficial) / "benchmarks" / bench / "gt.log")) {
        out[{e.i, e.j}] = e.T;
    }
    return out;
}

TEST(RgbdFragments, WindowsFramesPosesAndImagesOfRedkitchen) {
    GMF_REQUIRE_DATA(gmf::test::real_data(kFrames));
    const Built& b = built();
    const auto& r = b.result;
    std::cout << "[ build ] 3 fragments at voxel 1 cm in " << b.seconds << " s\n";
    EXPECT_EQ(r.scene, "7-scenes-redkitchen");
    EXPECT_EQ(r.n_fragments, 8);  // frames 0..375 span windows 0..7
    ASSERT_EQ(r.fragments.size(), 3u);
    EXPECT_EQ(r.built, 3u);
    const std::vector<std::vector<int>> frames = {{0, 25}, {300, 325}, {350, 375}};
    const fs::path dir = b.out / "fragments/7-scenes-redkitchen";
    for (std::size_t n = 0; n < 3; ++n) {
        const RgbdFragment& f = r.fragments[n];
        EXPECT_EQ(f.index, std::vector<int>({0, 6, 7})[n]);
        EXPECT_EQ(f.sequence, "seq-01");
        EXPECT_EQ(f.frames, frames[n]);
        EXPECT_EQ(f.image_frame, frames[n][0]);  // rule reference
        const std::string stem = "cloud_bin_" + std::to_string(f.index);
        const fs::path src = b.scene / "seq-01" / io::frame_stem(frames[n][0]);
        EXPECT_EQ(io::read_file(dir / (stem + ".color.jpg")),
                  io::read_file(src.string() + ".color.jpg"));
        EXPECT_EQ(io::read_pose(dir / (stem + ".pose.txt")),
                  io::read_pose(src.string() + ".pose.txt"));
        const auto j = nlohmann::json::parse(io::read_file(dir / (stem + ".json")));
        EXPECT_EQ(j["image"]["rule"], "reference");
        EXPECT_EQ(j["image"]["frame"], frames[n][0]);
        EXPECT_EQ(j["frames"], nlohmann::json(frames[n]));
        EXPECT_EQ(j["settings"]["voxel_size"], 0.01);
        EXPECT_EQ(j["settings"]["depth_trunc"], 6.0);
        EXPECT_EQ(j["points"], f.points);
        EXPECT_EQ(io::read_point_cloud(dir / (stem + ".ply")).size(), f.points);
        std::cout << "[ build ] " << stem << ": " << f.points << " points\n";
    }
    EXPECT_EQ(io::read_file(dir / "camera-intrinsics.txt"),
              io::read_file(b.scene / "camera-intrinsics.txt"));
}

TEST(RgbdFragments, CloudsLieOnTheOfficialFragments) {
    GMF_REQUIRE_DATA(gmf::test::real_data(kOfficial));
    const Built& b = built();
    const fs::path ours = b.out / "fragments/7-scenes-redkitchen";
    const fs::path off = gmf::test::real_data(kOfficial);
    struct Case {
        int k;
        fs::path official;
        double max_median;
    };
    // The GeoTransformer clouds are 2.5 cm voxel centroids, so even a perfect fragment sits up to
    // ~1 cm from them; the MAC clouds are the full-resolution fragments.
    for (const Case& c : {Case{0, off / "mac_demo_pair_0_7/cloud_bin_0.pcd", 0.01},
                          Case{7, off / "mac_demo_pair_0_7/cloud_bin_7.pcd", 0.01},
                          Case{0, off / "geotransformer_demo_pair_0_6/cloud_bin_0.ply", 0.015},
                          Case{6, off / "geotransformer_demo_pair_0_6/cloud_bin_6.ply", 0.015}}) {
        const PointCloud mine =
            io::read_point_cloud(ours / ("cloud_bin_" + std::to_string(c.k) + ".ply"));
        const double med = test::median_nn_distance(mine, io::read_point_cloud(c.official));
        std::cout << "[ official ] cloud_bin_" << c.k << " vs " << c.official.filename().string()
                  << " (" << c.official.parent_path().filename().string()
                  << "): median NN distance " << med * 1000 << " mm\n";
        EXPECT_LT(med, c.max_median) << c.official;
    }
}

TEST(RgbdFragments, GroundTruthMatchesTheOfficialGtLog) {
    GMF_REQUIRE_DATA(gmf::test::real_data(kOfficial));
    const Built& b = built();
    auto match = official_log("3DMatch"), lomatch = official_log("3DLoMatch");
    ASSERT_EQ(b.result.pairs.size(), 3u);
    for (const RgbdFragmentPair& p : b.result.pairs) {
        const bool in_match = match.count({p.i, p.j}) > 0;
        const Eigen::Matrix4d T = in_match ? match[{p.i, p.j}] : lomatch.at({p.i, p.j});
        const double err = (p.T_i_j - T).cwiseAbs().maxCoeff();
        std::cout << "[ gt ] (" << p.i << ", " << p.j << "): max |T - official| = " << err
                  << ", overlap i->j " << p.overlap.ratio_i << ", j->i " << p.overlap.ratio_j
                  << ": ours " << (p.benchmark.empty() ? "none" : p.benchmark) << ", official "
                  << (in_match ? "3DMatch" : "3DLoMatch") << "\n";
        EXPECT_LT(err, 1e-4);
        EXPECT_EQ(p.benchmark, in_match ? "3DMatch" : "3DLoMatch") << p.i << " " << p.j;
    }
    // The layout is what FragmentDataset (and so `gmf evaluate`) reads.
    for (const char* bench : {"3DMatch", "3DLoMatch"}) {
        FragmentDatasetOptions o;
        o.benchmark = bench;
        const FragmentDataset ds(b.out, o);
        for (const auto& p : ds.pairs()) {
            EXPECT_TRUE(fs::exists(p.src_cloud) && fs::exists(p.tgt_cloud));
            EXPECT_FALSE(p.src_image.empty() || p.tgt_image.empty());
            EXPECT_GE(p.overlap, 0.0);
        }
        EXPECT_EQ(ds.pairs().size(),
                  std::string(bench) == "3DMatch" ? b.result.match_pairs : b.result.lomatch_pairs);
    }
}

// Our overlap definition on the official clouds against the official gt_overlap.log.
TEST(RgbdFragments, OverlapDefinitionReproducesOfficialGtOverlap) {
    GMF_REQUIRE_DATA(gmf::test::real_data(kOfficial));
    const fs::path off = gmf::test::real_data(kOfficial);
    std::map<std::pair<int, int>, double> official;
    for (const auto& e : io::read_gt_overlap(off / "benchmarks/3DMatch/gt_overlap.log"))
        official[{e.i, e.j}] = e.overlap;
    const auto ov07 =
        fragment_overlap(io::read_point_cloud(off / "mac_demo_pair_0_7/cloud_bin_0.pcd"),
                         io::read_point_cloud(off / "mac_demo_pair_0_7/cloud_bin_7.pcd"),
                         io::read_pose(off / "mac_demo_pair_0_7/gt_T_0_7.txt"));
    const auto ov06 =
        fragment_overlap(io::read_point_cloud(off / "geotransformer_demo_pair_0_6/cloud_bin_0.ply"),
                         io::read_point_cloud(off / "geotransformer_demo_pair_0_6/cloud_bin_6.ply"),
                         io::read_pose(off / "geotransformer_demo_pair_0_6/gt_T_0_6.txt"));
    std::cout << "[ overlap ] official clouds (0,7): i->j " << ov07.ratio_i << ", j->i "
              << ov07.ratio_j << " (gt_overlap " << official.at({0, 7}) << "); (0,6): i->j "
              << ov06.ratio_i << ", j->i " << ov06.ratio_j << " (gt_overlap " << official.at({0, 6})
              << ")\n";
    EXPECT_NEAR(ov07.ratio_i, official.at({0, 7}), 0.01);
    // The GeoTransformer clouds are 2.5 cm voxel centroids, sparser than the 1 cm clouds the
    // official value was counted on: a looser match.
    EXPECT_NEAR(ov06.ratio_i, official.at({0, 6}), 0.05);
}

TEST(RgbdFragments, CoverageRulePicksTheFrameThatSeesMostPoints) {
    GMF_REQUIRE_DATA(gmf::test::real_data(kFrames));
    const fs::path root = gmf::test::scratch_dir();
    const fs::path scene = link_scene(root, {300, 325, 350, 375});
    // Frame 301 is a copy of frame 300: the two tie, and the tie goes to the earlier frame.
    for (const char* suffix : {".color.jpg", ".depth.png", ".pose.txt"}) {
        fs::create_symlink(fs::read_symlink(scene / "seq-01" / (io::frame_stem(300) + suffix)),
                           scene / "seq-01" / (io::frame_stem(301) + suffix));
    }
    RgbdFragmentOptions o = quiet();
    o.image_rule = FragmentImageRule::kCoverage;
    o.voxel_size = 0.012;  // speed; the rule does not depend on it
    o.sdf_trunc = 0.06;
    const auto r = build_fragments(scene, root / "out", o);
    ASSERT_EQ(r.fragments.size(), 2u);
    const PinholeIntrinsics K = io::read_intrinsics(scene / "camera-intrinsics.txt");
    for (const RgbdFragment& f : r.fragments) {
        const fs::path stem =
            root / "out/fragments/7-scenes-redkitchen" / ("cloud_bin_" + std::to_string(f.index));
        const PointCloud cloud = io::read_point_cloud(stem.string() + ".ply");
        // Count independently: points inside frame n's image, not behind its depth by > 3 cm.
        std::vector<std::size_t> counts;
        for (int id : f.frames) {
            const fs::path fr = scene / "seq-01" / io::frame_stem(id);
            const DepthImage depth = io::read_depth_png(fr.string() + ".depth.png");
            const Eigen::Matrix4d T = io::read_pose(fr.string() + ".pose.txt").inverse() * f.pose;
            std::size_t c = 0;
            for (const auto& p : cloud.points) {
                const Eigen::Vector3d q = T.topLeftCorner<3, 3>() * p + T.topRightCorner<3, 1>();
                Eigen::Vector2d uv;
                if (!geometry::project(K, q, &uv)) continue;
                const int x = int(std::lround(uv.x())), y = int(std::lround(uv.y()));
                if (x < 0 || y < 0 || x >= depth.width || y >= depth.height) continue;
                const float d = depth.at(x, y);
                c += d > 0.0f && q.z() <= d + 0.03;
            }
            counts.push_back(c);
        }
        if (f.index == 6) {
            ASSERT_EQ(f.frames, (std::vector<int>{300, 301, 325}));
            EXPECT_EQ(counts[0], counts[1]);
        }
        const auto best = std::max_element(counts.begin(), counts.end()) - counts.begin();
        const auto j = nlohmann::json::parse(io::read_file(stem.string() + ".json"));
        std::cout << "[ coverage ] cloud_bin_" << f.index << " (" << cloud.size() << " points):";
        for (std::size_t n = 0; n < counts.size(); ++n)
            std::cout << " frame " << f.frames[n] << " sees " << counts[n] << ";";
        std::cout << " -> image frame " << f.image_frame << "\n";
        EXPECT_EQ(f.image_frame, f.frames[std::size_t(best)]);
        EXPECT_EQ(j["image"]["rule"], "coverage");
        EXPECT_EQ(j["image"]["frame"], f.image_frame);
        // Our count inverts pose products slightly differently: a few boundary pixels may flip.
        EXPECT_NEAR(j["image"]["visible_points"].get<double>(), double(counts[std::size_t(best)]),
                    0.001 * double(cloud.size()));
    }
}

TEST(RgbdFragments, SecondRunWritesNothingAndChangedSettingsRebuild) {
    GMF_REQUIRE_DATA(gmf::test::real_data(kFrames));
    const fs::path root = gmf::test::scratch_dir();
    const fs::path scene = link_scene(root, {0, 25, 300});
    RgbdFragmentOptions o = quiet();
    o.voxel_size = 0.012;  // speed
    o.sdf_trunc = 0.06;
    const auto first = build_fragments(scene, root / "out", o);
    EXPECT_EQ(first.built, 2u);
    std::map<fs::path, fs::file_time_type> times;
    for (const auto& e : fs::recursive_directory_iterator(root / "out")) {
        if (e.is_regular_file()) times[e.path()] = e.last_write_time();
    }
    EXPECT_EQ(
        times.size(),
        2u * 4 + 1 + 4);  // ply, image, pose, json per fragment, intrinsics, 2 x (gt.log, overlap)
    EXPECT_EQ(first.files_written, times.size());
    const auto second = build_fragments(scene, root / "out", o);
    EXPECT_EQ(second.built, 0u);
    EXPECT_EQ(second.kept, 2u);
    EXPECT_EQ(second.files_written, 0u);
    for (const auto& [path, t] : times) EXPECT_EQ(fs::last_write_time(path), t) << path;
    ASSERT_EQ(second.pairs.size(), 1u);
    EXPECT_EQ(second.pairs[0].overlap.ratio_i, first.pairs[0].overlap.ratio_i);
    o.depth_trunc = 3.0;
    const auto third = build_fragments(scene, root / "out", o);
    EXPECT_EQ(third.built, 2u);
    const auto j = nlohmann::json::parse(
        io::read_file(root / "out/fragments/7-scenes-redkitchen/cloud_bin_0.json"));
    EXPECT_EQ(j["settings"]["depth_trunc"], 3.0);
}

// `gmf prepare --shard I/N`: each shard fuses its block of windows; the pairs and benchmark files
// come once every fragment is there, and equal those of one unsharded build.
TEST(RgbdFragments, ShardsFuseTheirWindowsAndTheLastMakesThePairs) {
    GMF_REQUIRE_DATA(gmf::test::real_data(kFrames));
    const fs::path root = gmf::test::scratch_dir();
    const fs::path scene = link_scene(root, {0, 25, 300});  // windows 0 and 6
    RgbdFragmentOptions o = quiet();
    o.voxel_size = 0.012;  // speed
    o.sdf_trunc = 0.06;
    const auto whole = build_fragments(scene, root / "whole", o);
    ASSERT_EQ(whole.pairs.size(), 1u);

    o.shard = parse_shard("1/2");
    const auto second_half = build_fragments(scene, root / "sharded", o);
    EXPECT_EQ(second_half.built, 1u);
    EXPECT_EQ(second_half.missing, 1u);
    EXPECT_FALSE(second_half.complete);
    ASSERT_EQ(second_half.fragments.size(), 1u);
    EXPECT_EQ(second_half.fragments[0].index, 6);
    EXPECT_TRUE(second_half.pairs.empty());
    EXPECT_FALSE(fs::exists(root / "sharded/benchmarks"));

    o.shard = parse_shard("0/2");
    const auto first_half = build_fragments(scene, root / "sharded", o);
    EXPECT_EQ(first_half.built, 1u);
    EXPECT_EQ(first_half.kept, 1u);  // shard 1's fragment
    EXPECT_EQ(first_half.missing, 0u);
    EXPECT_TRUE(first_half.complete);
    ASSERT_EQ(first_half.pairs.size(), 1u);
    EXPECT_EQ(first_half.pairs[0].overlap.ratio_i, whole.pairs[0].overlap.ratio_i);
    EXPECT_EQ(first_half.pairs[0].T_i_j, whole.pairs[0].T_i_j);
    for (const char* file : {"benchmarks/3DMatch/7-scenes-redkitchen/gt_overlap.log",
                             "fragments/7-scenes-redkitchen/cloud_bin_6.ply"}) {
        EXPECT_EQ(io::read_file(root / "sharded" / file), io::read_file(root / "whole" / file))
            << file;
    }
    o.shard = Shard{2, 2};  // index out of range
    EXPECT_THROW(build_fragments(scene, root / "sharded", o), InvalidArgument);
}

TEST(RgbdFragments, ErrorsNameTheFile) {
    GMF_REQUIRE_DATA(gmf::test::real_data(kFrames));
    RgbdFragmentOptions o = quiet();
    o.voxel_size = 0.02;
    o.sdf_trunc = 0.1;
    o.fragments = {0};
    auto scene_with = [](const std::function<void(const fs::path& seq)>& edit) {
        const fs::path scene = link_scene(gmf::test::scratch_dir(), {0, 25});
        edit(scene / "seq-01");
        return scene;
    };
    const fs::path out = gmf::test::scratch_dir();
    {
        const fs::path s = scene_with(
            [](const fs::path& seq) { fs::remove(seq.parent_path() / "camera-intrinsics.txt"); });
        EXPECT_TRUE(
            (throws_with<IoError>([&] { build_fragments(s, out, o); },
                                  {"7-scenes-redkitchen/camera-intrinsics.txt", "missing"})));
    }
    {
        const fs::path s =
            scene_with([](const fs::path& seq) { fs::remove(seq / "frame-000025.depth.png"); });
        EXPECT_TRUE((throws_with<IoError>(
            [&] { build_fragments(s, out, o); },
            {"seq-01/frame-000025.depth.png", "missing", "colour image but no depth"})));
    }
    {
        const fs::path s =
            scene_with([](const fs::path& seq) { fs::remove(seq / "frame-000025.pose.txt"); });
        EXPECT_TRUE((throws_with<IoError>([&] { build_fragments(s, out, o); },
                                          {"seq-01/frame-000025.pose.txt", "missing", "no pose"})));
    }
    {
        const fs::path s = scene_with([](const fs::path& seq) {
            fs::remove(seq / "frame-000000.depth.png");
            DepthImage d;
            d.width = 320;
            d.height = 240;
            d.data.assign(320 * 240, 1.0f);
            io::write_depth_png(seq / "frame-000000.depth.png", d);
        });
        EXPECT_TRUE((throws_with<FormatError>(
            [&] { build_fragments(s, out, o); },
            {"frame-000000.depth.png is 320x240", "frame-000000.color.jpg is 640x480"})));
    }
    {
        const fs::path s = scene_with([](const fs::path& seq) {
            fs::remove(seq / "frame-000000.pose.txt");
            io::write_file_atomic(seq / "frame-000000.pose.txt",
                                  "1 0 0 0\n0 1 0 nan\n0 0 1 0\n0 0 0 1\n");
        });
        EXPECT_TRUE((throws_with<FormatError>([&] { build_fragments(s, out, o); },
                                              {"seq-01/frame-000000.pose.txt", "non-finite"})));
    }
    {
        const fs::path s = scene_with([](const fs::path&) {});
        RgbdFragmentOptions o3 = o;
        o3.fragments = {1};  // frames 50..99: none with frames 0 and 25 only... n = 1
        EXPECT_TRUE((throws_with<InvalidArgument>([&] { build_fragments(s, out, o3); },
                                                  {"fragments: 1", "has fragments 0..0"})));
        const fs::path s2 = link_scene(gmf::test::scratch_dir(), {0, 300});
        o3.fragments = {3};
        EXPECT_TRUE((throws_with<InvalidArgument>(
            [&] { build_fragments(s2, out, o3); },
            {"seq-01", "fragment 3 (frames 150..199)", "has no frames"})));
    }
    {
        const fs::path s = scene_with([](const fs::path& seq) { fs::remove_all(seq); });
        EXPECT_TRUE(
            (throws_with<IoError>([&] { build_fragments(s, out, o); }, {"no seq-* folder"})));
    }
    RgbdFragmentOptions bad = o;
    bad.voxel_size = -1;
    EXPECT_TRUE((throws_with<InvalidArgument>([&] { bad.validate(); },
                                              {"RgbdFragmentOptions.voxel_size = -1"})));
    bad = o;
    bad.frames_per_fragment = 0;
    EXPECT_TRUE(
        (throws_with<InvalidArgument>([&] { bad.validate(); }, {"frames_per_fragment = 0"})));
    EXPECT_TRUE((throws_with<InvalidArgument>([&] { parse_fragment_image_rule("best"); },
                                              {"'best'", "reference or coverage"})));
    EXPECT_FALSE(fs::exists(out / "fragments/7-scenes-redkitchen/cloud_bin_0.ply"));
}

}  // namespace
}  // namespace gmf::data
