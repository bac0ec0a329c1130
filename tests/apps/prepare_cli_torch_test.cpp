// SPDX-License-Identifier: MIT
// `gmf prepare` end to end on a two-split fragment dataset: the summary table, prepared.json, the
// resumed second run, and its errors.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>

#include "gmf/io/atomic_file.hpp"
#include "test_data.hpp"
#include "training/training_fixtures.hpp"

namespace gmf::training {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

test::CliRun prepare_cli_run(const std::string& args) { return test::run_gmf("prepare", args); }

TEST(PrepareCli, SynthDatasetGivesASummaryAManifestAndResumes) {
    const fs::path dir = test::scratch_dir();
    fixtures::write_fragment_dataset(dir / "data", {"train", "val"});
    const std::string args = "synth --root " + (dir / "data").string() + " --out " +
                             (dir / "cache").string() + " --quiet";
    const test::CliRun first = prepare_cli_run(args);
    ASSERT_EQ(first.code, 0) << first.out;
    EXPECT_THAT(first.out, HasSubstr("| train | 3DMatch | 1 | 0 |"));
    EXPECT_THAT(first.out, HasSubstr("| val | 3DMatch | 1 | 0 |"));

    const auto m = nlohmann::json::parse(io::read_file(dir / "cache" / "prepared.json"));
    EXPECT_EQ(m["format"], "gmf-prepared");
    // The FPFH it matched with (3DMatch's), for evaluate/experiment to match the same way.
    EXPECT_EQ(m["fpfh"]["voxel_size"], 0.05);
    EXPECT_EQ(m["fpfh"]["feature_radius"], 0.25);
    ASSERT_EQ(m["sets"].size(), 2u);
    const auto& train = m["sets"][0];
    EXPECT_EQ(train["label"], "train");
    EXPECT_EQ(train["computed"], 1);
    ASSERT_EQ(train["per_pair"].size(), 1u);
    const auto& pair = train["per_pair"][0];
    EXPECT_GT(pair["correspondences"].get<int>(), 100);
    // The fixture's second fragment is the first one seen from another pose, so some FPFH
    // matches are right (5% here, like 3DMatch); the summary's mean is the one pair's ratio.
    EXPECT_GT(pair["inlier_ratio"].get<double>(), 0.01);
    EXPECT_LE(pair["inlier_ratio"].get<double>(), 1.0);
    EXPECT_DOUBLE_EQ(train["mean_inlier_ratio"].get<double>(), pair["inlier_ratio"].get<double>());
    EXPECT_TRUE(fs::is_directory(train["cache_folder"].get<std::string>()));

    const test::CliRun second = prepare_cli_run(args);
    ASSERT_EQ(second.code, 0) << second.out;
    const auto m2 = nlohmann::json::parse(io::read_file(dir / "cache" / "prepared.json"));
    EXPECT_EQ(m2["sets"][0]["computed"], 0);
    EXPECT_EQ(m2["sets"][0]["loaded"], 1);
    EXPECT_EQ(m2["sets"][0]["per_pair"], m["sets"][0]["per_pair"]);

    // --voxel: PointDSC's radii (2v, 5v), recorded.
    const test::CliRun coarse =
        prepare_cli_run("synth --root " + (dir / "data").string() + " --out " +
                        (dir / "coarse").string() + " --quiet --voxel 0.08");
    ASSERT_EQ(coarse.code, 0) << coarse.out;
    const auto mc = nlohmann::json::parse(io::read_file(dir / "coarse" / "prepared.json"));
    EXPECT_EQ(mc["fpfh"]["voxel_size"], 0.08);
    EXPECT_DOUBLE_EQ(mc["fpfh"]["normal_radius"].get<double>(), 0.16);
    EXPECT_DOUBLE_EQ(mc["fpfh"]["feature_radius"].get<double>(), 0.40);
}

// --shard I/N: each shard prepares its block of the pairs into the shared cache and writes its own
// manifest; the unsharded command afterwards computes nothing and lists what one run would.
TEST(PrepareCli, ShardsPrepareTheirBlocksAndTheUnshardedRunListsThemAll) {
    const fs::path dir = test::scratch_dir();
    fixtures::write_fragment_dataset(dir / "data", {"train", "val"});
    const std::string root = " --root " + (dir / "data").string();
    const test::CliRun whole = prepare_cli_run("synth" + root + " --out " +
                                               (dir / "whole").string() + " --quiet");
    ASSERT_EQ(whole.code, 0) << whole.out;
    const std::string sharded = " --out " + (dir / "sharded").string() + " --quiet";
    std::size_t computed = 0;
    for (const char* shard : {"1/2", "0/2"}) {
        const test::CliRun r = prepare_cli_run("synth" + root + sharded + " --shard " + shard);
        ASSERT_EQ(r.code, 0) << r.out;
        const std::string name = std::string("prepared.shard-") + shard[0] + "-of-2.json";
        const auto m = nlohmann::json::parse(io::read_file(dir / "sharded" / name));
        EXPECT_EQ(m["shard"]["index"], shard[0] - '0');
        EXPECT_EQ(m["shard"]["count"], 2);
        for (const auto& set : m["sets"]) computed += set["computed"].get<std::size_t>();
    }
    EXPECT_EQ(computed, 2u);  // each split's one pair, by the shard whose block holds it
    EXPECT_FALSE(fs::exists(dir / "sharded" / "prepared.json"));
    const test::CliRun merged = prepare_cli_run("synth" + root + sharded);
    ASSERT_EQ(merged.code, 0) << merged.out;
    const auto a = nlohmann::json::parse(io::read_file(dir / "whole" / "prepared.json"));
    const auto b = nlohmann::json::parse(io::read_file(dir / "sharded" / "prepared.json"));
    ASSERT_EQ(b["sets"].size(), a["sets"].size());
    for (std::size_t k = 0; k < a["sets"].size(); ++k) {
        EXPECT_EQ(b["sets"][k]["computed"], 0);
        EXPECT_EQ(b["sets"][k]["per_pair"], a["sets"][k]["per_pair"]);
        EXPECT_EQ(b["sets"][k]["mean_inlier_ratio"], a["sets"][k]["mean_inlier_ratio"]);
    }
    const test::CliRun bad = prepare_cli_run("synth" + root + sharded + " --shard 2/2");
    EXPECT_EQ(bad.code, 2);
    EXPECT_THAT(bad.out, HasSubstr("--shard 2/2: needs 0 <= I < N"));
    const test::CliRun kitti = prepare_cli_run("kitti" + root + sharded + " --shard 0/2");
    EXPECT_EQ(kitti.code, 2);
    EXPECT_THAT(kitti.out, HasSubstr("--sequences"));
}

TEST(PrepareCli, BadInputIsAClearError) {
    const fs::path dir = test::scratch_dir();
    test::CliRun r = prepare_cli_run("synth --root " + (dir / "nope").string() + " --out " +
                                      (dir / "c").string());
    EXPECT_EQ(r.code, 2);
    EXPECT_THAT(r.out, HasSubstr("nope: no such dataset folder"));

    fs::create_directories(dir / "empty");
    r = prepare_cli_run("synth --root " + (dir / "empty").string() + " --out " + (dir / "c").string());
    EXPECT_EQ(r.code, 2);
    EXPECT_THAT(r.out, HasSubstr("not a `gmf synth` root"));

    fixtures::write_fragment_dataset(dir / "data", {"test"});
    r = prepare_cli_run("synth --root " + (dir / "data").string() + " --out " +
                        (dir / "c").string() + " --descriptors fcgf");
    EXPECT_EQ(r.code, 2);
    EXPECT_THAT(r.out, HasSubstr("--descriptor-root"));

    r = prepare_cli_run("kitti --root " + (dir / "empty").string() + " --out " + (dir / "c").string());
    EXPECT_EQ(r.code, 2);
    EXPECT_THAT(r.out, HasSubstr("sequences"));
}

}  // namespace
}  // namespace gmf::training
