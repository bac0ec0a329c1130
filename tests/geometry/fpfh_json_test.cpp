// SPDX-License-Identifier: MIT
#include "gmf/geometry/fpfh_json.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "gmf/core/error.hpp"
#include "gmf/pipeline/register_pair.hpp"

namespace gmf::geometry {
namespace {

TEST(FPFHJson, RoundTripsAndKeepsDefaultsForAbsentKeys) {
    FPFHOptions o = FPFHOptions::for_voxel(0.3);
    o.feature_max_nn = 64;
    o.l2_normalize = false;
    const FPFHOptions back = fpfh_options_from_json(fpfh_options_json(o), "x");
    EXPECT_EQ(back.voxel_size, 0.3);
    EXPECT_DOUBLE_EQ(back.normal_radius, 0.6);
    EXPECT_DOUBLE_EQ(back.feature_radius, 1.5);
    EXPECT_EQ(back.normal_max_nn, 30);
    EXPECT_EQ(back.feature_max_nn, 64);
    EXPECT_FALSE(back.l2_normalize);
    const FPFHOptions partial = fpfh_options_from_json({{"voxel_size", 0.1}}, "x");
    EXPECT_EQ(partial.voxel_size, 0.1);
    EXPECT_EQ(partial.feature_radius, FPFHOptions().feature_radius);
}

TEST(FPFHJson, BadValuesNameTheFileAndTheKey) {
    try {
        fpfh_options_from_json({{"voxel_size", "big"}}, "cache/prepared.json");
        FAIL() << "no error";
    } catch (const InvalidArgument& e) {
        EXPECT_THAT(e.what(), ::testing::HasSubstr("cache/prepared.json"));
        EXPECT_THAT(e.what(), ::testing::HasSubstr("voxel_size"));
    }
    EXPECT_THROW(fpfh_options_from_json({{"feature_radius", -1.0}}, "p"), InvalidArgument);
    EXPECT_THROW(fpfh_options_from_json(nlohmann::json::array(), "p"), InvalidArgument);
}

TEST(FPFHJson, DatasetSettingsFollowSpec6) {
    const auto match = pipeline::RegisterOptions::for_dataset("3DMatch");
    EXPECT_EQ(match.fpfh.voxel_size, 0.05);
    EXPECT_EQ(match.fpfh.normal_radius, 0.10);
    EXPECT_EQ(match.fpfh.feature_radius, 0.25);
    EXPECT_EQ(match.ransac.inlier_threshold, 0.10);
    EXPECT_EQ(pipeline::RegisterOptions::for_dataset("3DLoMatch").fpfh.voxel_size, 0.05);
    const auto kitti = pipeline::RegisterOptions::for_dataset("KITTI");
    EXPECT_EQ(kitti.fpfh.voxel_size, 0.3);
    EXPECT_DOUBLE_EQ(kitti.fpfh.normal_radius, 0.6);
    EXPECT_DOUBLE_EQ(kitti.fpfh.feature_radius, 1.5);
    EXPECT_EQ(kitti.ransac.inlier_threshold, 0.6);
    EXPECT_THROW(pipeline::RegisterOptions::for_dataset("ScanNet"), InvalidArgument);
}

// nlohmann's get<int>() of 1e300 is an out-of-range float-to-int cast (undefined behaviour), and of
// 2.5 a silent truncation: the recorded FPFH options are read with strict types.
TEST(FPFHJson, OptionsOfTheWrongTypeOrOutOfRangeAreRefused) {
    for (const char* bad : {R"({"normal_max_nn": 1e300})", R"({"normal_max_nn": 2.5})",
                            R"({"feature_max_nn": 4294967296})", R"({"l2_normalize": 1})",
                            R"({"voxel_size": "0.05"})", R"({"feature_max_nn": -5})"}) {
        EXPECT_THROW(fpfh_options_from_json(nlohmann::json::parse(bad), "f"), InvalidArgument)
            << bad;
    }
    const auto o = fpfh_options_from_json(
        nlohmann::json::parse(R"({"voxel_size": 1, "normal_max_nn": 31, "l2_normalize": false})"),
        "f");
    EXPECT_DOUBLE_EQ(o.voxel_size, 1.0);
    EXPECT_EQ(o.normal_max_nn, 31);
    EXPECT_FALSE(o.l2_normalize);
}

}  // namespace
}  // namespace gmf::geometry
