// SPDX-License-Identifier: MIT
// The umbrella headers of the areas without LibTorch compile together, and one call through each
// gives its area's documented answer.
#include "gmf/core.hpp"
#include "gmf/correspondence.hpp"
#include "gmf/data.hpp"
#include "gmf/estimators.hpp"
#include "gmf/evaluation.hpp"
#include "gmf/experiments/report.hpp"
#include "gmf/geometry.hpp"
#include "gmf/io.hpp"
#include "gmf/pipeline.hpp"

#include <gtest/gtest.h>

namespace gmf {
namespace {

TEST(Umbrellas, CoreAreasCompileTogetherAndAnswer) {
    EXPECT_EQ(parse_shard("1/3").block(9), (std::pair<std::size_t, std::size_t>{3, 6}));
    EXPECT_EQ(evaluation::Protocol::for_dataset("KITTI").inlier_threshold_m, 0.6);
    EXPECT_DOUBLE_EQ(pipeline::RegisterOptions::for_dataset("KITTI").fpfh.voxel_size, 0.3);
    EXPECT_FALSE(correspondence::MatchOptions().mutual);
    EXPECT_EQ(io::frame_stem(7), "frame-000007");
    EXPECT_EQ(experiments::ReportOptions().max_lines, 150u);
}

}  // namespace
}  // namespace gmf
