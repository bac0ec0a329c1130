// SPDX-License-Identifier: MIT
#include "gmf/data/datasets/prepared_manifest.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <fstream>

#include "gmf/core/error.hpp"
#include "test_data.hpp"

namespace gmf::data {
namespace {

using ::testing::HasSubstr;

std::string manifest_error(const std::string& text) {
    try {
        parse_prepared_manifest(text, "cache/prepared.json");
    } catch (const FormatError& e) {
        return e.what();
    }
    ADD_FAILURE() << "expected a FormatError for " << text;
    return {};
}

TEST(PreparedManifest, ReadsTheSetsAndTheFpfhOfWhatPrepareWrites) {
    const auto dir = test::scratch_dir();
    std::ofstream(dir / "prepared.json")
        << R"({"format": "gmf-prepared", "fpfh": {"voxel_size": 0.025, "normal_max_nn": 40},
              "sets": [{"label": "redkitchen", "root": "/data/layout", "benchmark": "3DMatch",
                        "pairs": 6, "per_pair": []},
                       {"label": "test", "root": "rel", "benchmark": "3DLoMatch"}]})";
    const PreparedManifest m = read_prepared_manifest(dir);
    ASSERT_EQ(m.sets.size(), 2u);
    EXPECT_EQ(m.sets[0].label, "redkitchen");
    EXPECT_EQ(m.sets[0].root, "/data/layout");
    EXPECT_EQ(m.sets[1].benchmark, "3DLoMatch");
    ASSERT_TRUE(m.fpfh.has_value());
    EXPECT_DOUBLE_EQ(m.fpfh->voxel_size, 0.025);
    EXPECT_EQ(m.fpfh->normal_max_nn, 40);
    EXPECT_DOUBLE_EQ(m.fpfh->feature_radius, geometry::FPFHOptions().feature_radius);
    EXPECT_FALSE(parse_prepared_manifest(R"({"sets": []})", "p").fpfh.has_value());
}

TEST(PreparedManifest, BadManifestsNameTheFileAndTheKey) {
    EXPECT_THAT(manifest_error("{"), HasSubstr("cache/prepared.json: not JSON"));
    EXPECT_THAT(manifest_error("[1, 2]"), HasSubstr("expected an object"));
    EXPECT_THAT(manifest_error("{}"), HasSubstr("cache/prepared.json: sets: missing"));
    EXPECT_THAT(manifest_error(R"({"sets": [{"label": "a", "benchmark": "3DMatch"}]})"),
                HasSubstr("sets[0].root: missing"));
    EXPECT_THAT(manifest_error(R"({"sets": [{"label": 3, "root": "r", "benchmark": "b"}]})"),
                HasSubstr("sets[0].label: a number, expected a string"));
    // fuzz_json's finding: a number beyond double is nlohmann's out_of_range, not parse_error,
    // and escaped as an uncaught exception.
    EXPECT_THAT(manifest_error(R"({"sets": [], "x": 1e3000000})"), HasSubstr("not JSON"));
    EXPECT_THAT(manifest_error(R"({"sets": [], "fpfh": {"normal_max_nn": 1e300}})"),
                HasSubstr("normal_max_nn"));
    EXPECT_THAT(manifest_error(R"({"sets": [], "fpfh": {"voxel_size": -1}})"),
                HasSubstr("voxel_size"));
}

}  // namespace
}  // namespace gmf::data
