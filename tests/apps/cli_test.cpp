// SPDX-License-Identifier: MIT
// End-to-end checks of the `gmf` command: real data in, numbers and exit codes out.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <array>
#include <cstdlib>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>

#include "gmf/correspondence/labels.hpp"
#include "gmf/evaluation/metrics.hpp"
#include "gmf/io/correspondence_file.hpp"
#include "gmf/io/image.hpp"
#include "gmf/io/point_cloud_io.hpp"
#include "gmf/io/rgbd.hpp"
#include "test_data.hpp"

namespace {

struct Run {
    int code = -1;
    std::string output;  // stdout and stderr together
};

Run run(const std::string& args) {
    Run r;
    const std::string cmd = gmf::test::gmf_binary() + " " + args + " 2>&1";
    FILE* pipe = popen(cmd.c_str(), "r");
    if (!pipe) return r;
    std::array<char, 4096> buf;
    while (std::size_t n = fread(buf.data(), 1, buf.size(), pipe)) r.output.append(buf.data(), n);
    const int status = pclose(pipe);
    r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    return r;
}

std::string q(const std::filesystem::path& p) { return "'" + p.string() + "'"; }

}  // namespace

TEST(Cli, HelpOnEverySubcommand) {
    for (const char* verb : {"synth", "match", "register", "evaluate"}) {
        const auto r = run(std::string(verb) + " --help");
        EXPECT_EQ(r.code, 0) << verb;
        EXPECT_NE(r.output.find("--help"), std::string::npos) << verb << ": " << r.output;
    }
}

TEST(Cli, RegisterRealPairWithFpfhRansac) {
    const auto dir = gmf::test::real_data("3dmatch_fragments_redkitchen/geotransformer_demo_pair_0_6");
    GMF_REQUIRE_DATA(dir);
    const auto frames = gmf::test::real_data("3dmatch_rgbd_7scenes_redkitchen/rgbd-frames");
    const auto out = gmf::test::scratch_dir() / "reg.json";
    const auto r = run("register " + q(dir / "cloud_bin_6.ply") + " " + q(dir / "cloud_bin_0.ply") +
                       " --src-image " + q(frames / "frame-000300.color.jpg") + " --tgt-image " +
                       q(frames / "frame-000000.color.jpg") + " --method ransac --json " + q(out));
    ASSERT_EQ(r.code, 0) << r.output;
    // RANSAC cannot read the images it was given: a warning, not a silent no-op (issue 16 item 7).
    EXPECT_NE(r.output.find("warning: --method ransac does not read images"), std::string::npos)
        << r.output;
    std::ifstream in(out);
    const auto j = nlohmann::json::parse(in);
    Eigen::Matrix4d T;
    for (int a = 0; a < 4; ++a)
        for (int b = 0; b < 4; ++b) T(a, b) = j["transform"][a][b].get<double>();
    const Eigen::Matrix4d gt = gmf::io::read_pose(dir / "gt_T_0_6.txt");
    EXPECT_LT(gmf::evaluation::rotation_error_deg(T.topLeftCorner<3, 3>(), gt.topLeftCorner<3, 3>()),
              15.0);
    EXPECT_LT((T.topRightCorner<3, 1>() - gt.topRightCorner<3, 1>()).norm(), 0.30);
    // Mutual matches by default for RGB-D fragments: 736 of the 3,955 source keypoints' matches.
    EXPECT_TRUE(j["options"]["mutual"].get<bool>());
    EXPECT_GT(j["num_correspondences"].get<int>(), 500);
    EXPECT_LT(j["num_correspondences"].get<int>(), 1500);
    EXPECT_GT(j["inliers"].size(), 10u);
    EXPECT_GT(j["time_ms"].get<double>(), 0.0);
    const auto every = gmf::test::run_register(q(dir / "cloud_bin_6.ply") + " " +
                                               q(dir / "cloud_bin_0.ply") +
                                               " --method ransac --no-mutual");
    ASSERT_EQ(every.code, 0) << every.out;
    const auto je = nlohmann::json::parse(every.json);
    EXPECT_FALSE(je["options"]["mutual"].get<bool>());
    EXPECT_GT(je["num_correspondences"].get<int>(), 3000);
}

TEST(Cli, MatchWritesCorrespondencesWithRealInlierRatio) {
    const auto dir = gmf::test::real_data("3dmatch_fragments_redkitchen/geotransformer_demo_pair_0_6");
    GMF_REQUIRE_DATA(dir);
    const auto out = gmf::test::scratch_dir() / "corr.txt";
    const auto r = run("match " + q(dir / "cloud_bin_6.ply") + " " + q(dir / "cloud_bin_0.ply") +
                       " --out " + q(out));
    ASSERT_EQ(r.code, 0) << r.output;
    const gmf::Correspondences c = gmf::io::read_correspondences(out);
    // NN matching on all keypoints (spec §6): one correspondence per source keypoint.
    EXPECT_GT(c.size(), 3000u);
    ASSERT_EQ(c.src_index.size(), c.size());
    const Eigen::Matrix4d gt = gmf::io::read_pose(dir / "gt_T_0_6.txt");
    const double ratio = gmf::correspondence::inlier_ratio(gmf::correspondence::inlier_labels(c, gt, 0.10));
    // 3DMatch FPFH inlier ratios are a few percent (spec §1); this pair gives about 8%.
    EXPECT_GT(ratio, 0.03);
    EXPECT_LT(ratio, 0.20);
}

TEST(Cli, SynthThenEvaluatePrintsTableAndJson) {
    const auto dir = gmf::test::scratch_dir() / "synth";
    auto r = run("synth --out " + q(dir) +
                 " --scenes 3 --fragments 4 --frames 2 --width 160 --height 120 --seed 7 --quiet");
    ASSERT_EQ(r.code, 0) << r.output;
    ASSERT_TRUE(std::filesystem::exists(dir / "dataset.json"));
    const auto json = dir / "eval.json";
    r = run("evaluate --dataset " + q(dir) + " --split train --benchmark all --method ransac " +
            "--iterations 5000 --quiet --json " + q(json));
    ASSERT_EQ(r.code, 0) << r.output;
    EXPECT_NE(r.output.find("| method | pairs | RR (%)"), std::string::npos) << r.output;
    std::ifstream in(json);
    const auto j = nlohmann::json::parse(in);
    for (const char* key : {"RR", "RE", "TE", "IP", "IR", "F1", "pairs"}) {
        EXPECT_TRUE(j.contains(key)) << key << " in " << j.dump();
    }
    EXPECT_GT(j["pairs"].get<int>(), 0);
    EXPECT_GE(j["RR"].get<double>(), 0.0);
    EXPECT_LE(j["RR"].get<double>(), 100.0);
}

// Four shards of an evaluation merge into exactly the unsharded run's metrics and records
// (issue 19 item 2); times are left out of the comparison, being measured per run.
TEST(Cli, ShardedEvaluationMergesToTheUnshardedMetrics) {
    const auto dir = gmf::test::scratch_dir();
    auto r = run("synth --out " + q(dir / "d") +
                 " --scenes 2 --fragments 8 --frames 2 --width 160 --height 120 --seed 7 "
                 "--train-fraction 1 --val-fraction 0 --quiet");
    ASSERT_EQ(r.code, 0) << r.output;
    const std::string eval = "evaluate --dataset " + q(dir / "d") +
                             " --split train --benchmark all --method ransac --iterations 5000 "
                             "--quiet --json ";
    r = run(eval + q(dir / "full.json"));
    ASSERT_EQ(r.code, 0) << r.output;
    std::string shards;
    for (int i = 0; i < 4; ++i) {
        const auto file = dir / ("shard" + std::to_string(i) + ".json");
        r = run(eval + q(file) + " --shard " + std::to_string(i) + "/4");
        ASSERT_EQ(r.code, 0) << r.output;
        shards = q(file) + " " + shards;  // any order
    }
    r = run("evaluate merge " + shards + " --json " + q(dir / "merged.json"));
    ASSERT_EQ(r.code, 0) << r.output;
    EXPECT_NE(r.output.find("| ransac-5k / 3DMatch |"), std::string::npos) << r.output;
    const auto read = [](const std::filesystem::path& p) {
        std::ifstream in(p);
        return nlohmann::json::parse(in);
    };
    nlohmann::json full = read(dir / "full.json"), merged = read(dir / "merged.json");
    ASSERT_GT(full["pairs"].get<int>(), 4);
    const auto strip_times = [](nlohmann::json& j) {
        j.erase("mean_time_ms");
        j.erase("seconds");
    };
    for (auto* j : {&full, &merged}) {
        strip_times(*j);
        for (auto& [b, bj] : (*j)["benchmarks"].items()) strip_times(bj);
        for (auto& p : (*j)["per_pair"]) {
            p.erase("time_ms");
            p.erase("rss_mib");
        }
        j->erase("shard");
    }
    EXPECT_EQ(merged["merged_shards"].get<int>(), 4);
    merged.erase("merged_shards");
    for (const char* key : {"RR", "RE", "TE", "IP", "IR", "F1", "scene_RR", "successes",
                            "input_inlier_ratio", "pairs"}) {
        EXPECT_EQ(full[key], merged[key]) << key;  // bit for bit
    }
    EXPECT_EQ(full["benchmarks"], merged["benchmarks"]);
    EXPECT_EQ(full["per_pair"], merged["per_pair"]);
    EXPECT_EQ(full, merged);

    // Not the shards of one run: a missing shard, and a shard of another method.
    r = run("evaluate merge " + q(dir / "shard0.json") + " " + q(dir / "shard1.json"));
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.output.find("shards 2, 3 of 4 are missing"), std::string::npos) << r.output;
    r = run("evaluate --dataset " + q(dir / "d") +
            " --split train --benchmark all --method ransac --iterations 4000 --quiet --shard 3/4"
            " --json " + q(dir / "other.json"));
    ASSERT_EQ(r.code, 0) << r.output;
    r = run("evaluate merge " + q(dir / "shard0.json") + " " + q(dir / "shard1.json") + " " +
            q(dir / "shard2.json") + " " + q(dir / "other.json"));
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.output.find("\"options\" differs"), std::string::npos) << r.output;
    r = run("evaluate --dataset " + q(dir / "d") + " --shard 4/4");
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.output.find("--shard 4/4: needs 0 <= I < N"), std::string::npos) << r.output;
}

TEST(Cli, RegisterFromCorrespondenceFileWithGroundTruth) {
    const auto dir = gmf::test::real_data("3dmatch_fragments_redkitchen/mac_fpfh_correspondences_24_59");
    GMF_REQUIRE_DATA(dir);
    // The correspondences need no clouds; any readable cloud satisfies the positional arguments.
    const auto r = gmf::test::run_register(q(dir / "cloud_bin_59.ply") + " " +
                                           q(dir / "cloud_bin_59.ply") + " --corr " +
                                           q(dir / "corr_data.txt") + " --gt " + q(dir / "GTmat.txt"));
    ASSERT_EQ(r.code, 0) << r.out;
    const auto j = nlohmann::json::parse(r.json);
    EXPECT_EQ(j["num_correspondences"].get<int>(), 5678);
    EXPECT_TRUE(j["success"].get<bool>()) << r.json;
    EXPECT_LT(j["re_deg"].get<double>(), 15.0);
    EXPECT_LT(j["te_cm"].get<double>(), 30.0);
    EXPECT_EQ(j["protocol"], "3DMatch");
    EXPECT_EQ(j["options"]["correspondences_file"], (dir / "corr_data.txt").string());
    // Stdout: the one line a person reads, with the errors against --gt.
    EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out;
    EXPECT_NE(r.out.find("sc2pcr (auto) | 5678 correspondences, "), std::string::npos) << r.out;
    EXPECT_NE(r.out.find(": success (3DMatch) | "), std::string::npos) << r.out;
    // No --method: the automatic choice runs, and the JSON says which and why (issue 16 item 7).
    EXPECT_EQ(j["method"], "sc2pcr");
    EXPECT_EQ(j["method_choice"].get<std::string>().rfind("auto: sc2pcr", 0), 0u) << r.json;
}

// --out writes the source in the target's frame, colours kept; --quiet prints nothing.
TEST(Cli, RegisterWritesTheAlignedSource) {
    const auto dir = gmf::test::real_data("3dmatch_fragments_redkitchen/geotransformer_demo_pair_0_6");
    GMF_REQUIRE_DATA(dir);
    const auto out = gmf::test::scratch_dir() / "aligned.ply";
    const auto r = gmf::test::run_register(q(dir / "cloud_bin_6.ply") + " " +
                                           q(dir / "cloud_bin_0.ply") + " --method ransac --out " +
                                           q(out) + " --quiet");
    ASSERT_EQ(r.code, 0) << r.out;
    EXPECT_EQ(r.out, "");
    const auto j = nlohmann::json::parse(r.json);
    Eigen::Matrix4d T;
    for (int a = 0; a < 4; ++a)
        for (int b = 0; b < 4; ++b) T(a, b) = j["transform"][a][b].get<double>();
    const gmf::PointCloud src = gmf::io::read_point_cloud(dir / "cloud_bin_6.ply");
    const gmf::PointCloud aligned = gmf::io::read_point_cloud(out);
    ASSERT_EQ(aligned.size(), src.size());
    EXPECT_EQ(aligned.has_colors(), src.has_colors());
    double worst = 0;
    for (std::size_t i = 0; i < src.size(); i += 97) {
        const Eigen::Vector3d p = T.topLeftCorner<3, 3>() * src.points[i] + T.topRightCorner<3, 1>();
        worst = std::max(worst, (p - aligned.points[i]).norm());
    }
    EXPECT_LT(worst, 1e-5);  // float32 in the PLY
    // Where the ground truth puts the source: within a few centimetres on average.
    const Eigen::Matrix4d gt = gmf::io::read_pose(dir / "gt_T_0_6.txt");
    double sum = 0;
    std::size_t n = 0;
    for (std::size_t i = 0; i < src.size(); i += 50, ++n) {
        const Eigen::Vector3d p = gt.topLeftCorner<3, 3>() * src.points[i] + gt.topRightCorner<3, 1>();
        sum += (p - aligned.points[i]).norm();
    }
    EXPECT_LT(sum / double(n), 0.10);
    EXPECT_GT(j["num_inliers"].get<std::size_t>(), 10u);
    EXPECT_EQ(j["preset"], "3dmatch");
    EXPECT_DOUBLE_EQ(j["options"]["voxel_m"].get<double>(), 0.05);
    EXPECT_EQ(j["time_breakdown_ms"].size(), 3u);
}

// A KITTI scan pair takes the LiDAR settings by itself (--preset auto): 30 cm voxel, radii
// 60 cm / 1.5 m, τ 60 cm, KITTI thresholds. With the RGB-D ones it returned t ~ 0 as valid.
TEST(Cli, RegisterKittiScansTakeTheLidarPreset) {
    const auto dir = gmf::test::real_data("kitti_format_samples/velodyne_patchworkpp");
    GMF_REQUIRE_DATA(dir);
    const auto r = gmf::test::run_register(q(dir / "000005.bin") + " " + q(dir / "000000.bin") +
                                           " --method ransac");
    ASSERT_EQ(r.code, 0) << r.out;
    const auto j = nlohmann::json::parse(r.json);
    EXPECT_EQ(j["preset"], "kitti");
    EXPECT_DOUBLE_EQ(j["options"]["voxel_m"].get<double>(), 0.3);
    EXPECT_DOUBLE_EQ(j["options"]["feature_radius_m"].get<double>(), 1.5);
    EXPECT_DOUBLE_EQ(j["options"]["inlier_threshold_m"].get<double>(), 0.6);
    // Five frames apart the car has driven ~3.6 m forward (x in the LiDAR frame).
    const double tx = j["transform"][0][3].get<double>();
    EXPECT_GT(tx, 2.0) << r.json;
    EXPECT_LT(tx, 6.0) << r.json;
    // An explicit flag still wins over the preset.
    const auto fine = gmf::test::run_register(q(dir / "000005.bin") + " " + q(dir / "000000.bin") +
                                              " --method ransac --voxel 0.5 --iterations 2000");
    ASSERT_EQ(fine.code, 0) << fine.out;
    EXPECT_DOUBLE_EQ(nlohmann::json::parse(fine.json)["options"]["voxel_m"].get<double>(), 0.5);
}

// Usage errors exit 2 (CLI11's own codes are 105-109); a mistyped command names the closest;
// a depth PNG is refused as a colour view; --device cuda without CUDA is one line.
TEST(Cli, UsageErrorsExitTwoWithOneLine) {
    const auto dir = gmf::test::scratch_dir();
    {
        std::ofstream(dir / "ok.ply") << "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
                                         "property float y\nproperty float z\nend_header\n0 0 0\n"
                                         "1 0 0\n0 1 0\n";
    }
    gmf::DepthImage depth;
    depth.width = 4;
    depth.height = 3;
    depth.data.assign(12, 1.5f);
    gmf::io::write_depth_png(dir / "d.png", depth);
    struct Case {
        std::string args, expect;
    };
    const std::string ok = q(dir / "ok.ply");
    const std::vector<Case> cases = {
        {"regster " + ok + " " + ok, "unknown command 'regster'; did you mean 'register'?"},
        {"evalute", "did you mean 'evaluate'?"},
        {"register", "SRC is required"},
        {"register " + ok + " " + ok + " --bogus", "--bogus"},
        {"register " + ok + " " + ok + " --method nosuch", "nosuch"},
        {"register " + ok + " " + ok + " --src-image " + q(dir / "d.png") + " --tgt-image " +
             q(dir / "d.png"),
         "a 16-bit single-channel PNG, i.e. a depth image"},
    };
    for (const auto& c : cases) {
        const auto r = run(c.args);
        EXPECT_EQ(r.code, 2) << c.args << "\n" << r.output;
        EXPECT_NE(r.output.find(c.expect), std::string::npos) << c.args << "\n" << r.output;
        EXPECT_LE(std::count(r.output.begin(), r.output.end(), '\n'), 2) << r.output;
    }
    EXPECT_EQ(run("register --help").code, 0);
    EXPECT_EQ(run("--version").code, 0);
}

TEST(Cli, BadInputsGiveOneLineAndNonZeroExit) {
    const auto dir = gmf::test::scratch_dir();
    {
        std::ofstream(dir / "bad.ply") << "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n";
        std::ofstream(dir / "two.txt") << "0 0 0 0 0 0\n1 0 0 1 0 0\n";
        std::ofstream(dir / "ok.ply") << "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"
                                         "property float y\nproperty float z\nend_header\n0 0 0\n";
        std::ofstream(dir / "nan.ply") << "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\n"
                                          "property float y\nproperty float z\nend_header\n0 0 0\n"
                                          "1 nan 2\n";
        std::ofstream(dir / "empty.ply") << "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\n"
                                            "property float y\nproperty float z\nend_header\n";
        std::ofstream(dir / "bad.png") << "not a png";
        std::ofstream corr(dir / "ten.txt");
        for (int i = 0; i < 10; ++i) corr << i << " " << i * i % 7 << " " << i % 3 << " 0 0 0\n";
        std::ofstream(dir / "far_gt.txt") << "1 0 0 1e300\n0 1 0 0\n0 0 1 0\n0 0 0 1\n";
    }
    // A 40 GB sparse file that is not a PLY (issue 21 item 4: was std::bad_alloc).
    { std::ofstream(dir / "huge.ply").put('\0'); }
    std::error_code sparse_error;
    std::filesystem::resize_file(dir / "huge.ply", 40ull << 30, sparse_error);
    struct Case {
        std::string args, expect;
    };
    const std::vector<Case> cases = {
        {"register " + q(dir / "missing.ply") + " " + q(dir / "ok.ply"), "missing.ply"},
        {"register " + q(dir / "bad.ply") + " " + q(dir / "ok.ply"), "bad.ply"},
        {"register " + q(dir / "ok.ply") + " " + q(dir / "ok.ply") + " --corr " + q(dir / "two.txt") +
             " --method svd",
         "correspondences"},
        {"evaluate --dataset " + q(dir / "nowhere"), "nowhere"},
        {"register " + q(dir / "nan.ply") + " " + q(dir / "ok.ply"), "nan.ply"},
        {"register " + q(dir / "empty.ply") + " " + q(dir / "ok.ply"), "empty.ply"},
        {"register " + q(dir / "ok.ply") + " " + q(dir / "ok.ply") + " --src-image " +
             q(dir / "bad.png"),
         "bad.png"},
        {"match " + q(dir / "ok.ply") + " " + q(dir / "missing.pcd") + " --out " +
             q(dir / "c.txt"),
         "missing.pcd"},
        {"synth --out " + q(dir / "s") + " --scenes 0", "scenes"},
        // --gt is read before the registration runs, and a translation of 1e300 m is refused.
        {"register " + q(dir / "ok.ply") + " " + q(dir / "ok.ply") + " --corr " + q(dir / "ten.txt") +
             " --method svd --gt " + q(dir / "far_gt.txt"),
         "far_gt.txt: translation component 1e+300 m is beyond 1e7 m"},
    };
    std::vector<Case> all = cases;
    if (!sparse_error) {
        all.push_back({"register " + q(dir / "huge.ply") + " " + q(dir / "ok.ply"),
                       "huge.ply: line 1: not a PLY file"});
    }
    for (const auto& c : all) {
        const auto r = run(c.args);
        EXPECT_NE(r.code, 0) << c.args;
        EXPECT_NE(r.output.find(c.expect), std::string::npos) << c.args << "\n" << r.output;
        EXPECT_LE(std::count(r.output.begin(), r.output.end(), '\n'), 2) << r.output;
        EXPECT_EQ(r.output.find("terminate"), std::string::npos) << r.output;
    }
}

// scripts/real-benchmark lays the real redkitchen fragments out as a benchmark (6 official
// 3DMatch pairs, 8 3DLoMatch ones, one .pcd fragment among them) and `gmf evaluate` runs FPFH +
// RANSAC over it: every 3DMatch pair registers, and the input inlier ratios are 3DMatch's.
TEST(Cli, EvaluateTheRealRedkitchenPairs) {
    const auto real = gmf::test::real_data("");
    GMF_REQUIRE_DATA(real / "3dmatch_fragments_redkitchen" / "benchmarks");
    const auto dir = gmf::test::scratch_dir();
    const std::string script = std::string(GMF_SOURCE_DIR) + "/scripts/real-benchmark";
    ASSERT_EQ(std::system((script + " " + q(dir / "real") + " " + q(real) + " 2>/dev/null").c_str()),
              0);
    EXPECT_TRUE(std::filesystem::exists(dir / "real/fragments/7-scenes-redkitchen/cloud_bin_7.pcd"));
    // The frames' intrinsics, for the models that look up each correspondence's pixel.
    EXPECT_TRUE(std::filesystem::exists(dir / "real/fragments/7-scenes-redkitchen/camera-intrinsics.txt"));
    const auto r = run("evaluate --dataset " + q(dir / "real") +
                       " --benchmark all --method ransac --quiet --json " + q(dir / "e.json"));
    ASSERT_EQ(r.code, 0) << r.output;
    std::ifstream in(dir / "e.json");
    const auto j = nlohmann::json::parse(in);
    const auto& m = j["benchmarks"]["3DMatch"];
    const auto& lo = j["benchmarks"]["3DLoMatch"];
    EXPECT_EQ(m["pairs"], 6);
    EXPECT_EQ(lo["pairs"], 8);
    EXPECT_DOUBLE_EQ(m["RR"].get<double>(), 100.0);
    EXPECT_LE(lo["RR"].get<double>(), 75.0);  // low overlap: RANSAC fails on most
    EXPECT_GT(m["input_inlier_ratio"].get<double>(), 5.0);
    EXPECT_LT(m["input_inlier_ratio"].get<double>(), 11.0);
    EXPECT_LT(lo["input_inlier_ratio"].get<double>(), m["input_inlier_ratio"].get<double>());
}
