// SPDX-License-Identifier: MIT
// `gmf prepare` end to end on a two-split fragment dataset: the summary table, prepared.json, the
// resumed second run, and its errors.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>

#include "gmf/io/atomic_file.hpp"
#include "test_data.hpp"
#include "training_fixtures.hpp"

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
