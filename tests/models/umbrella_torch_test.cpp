// SPDX-License-Identifier: MIT
// The umbrella headers of the LibTorch areas compile together with the others, and the backbone
// registry they declare lists the learned methods.
#include "gmf/core.hpp"
#include "gmf/experiments.hpp"
#include "gmf/models.hpp"
#include "gmf/pipeline.hpp"
#include "gmf/training.hpp"

#include <gtest/gtest.h>

namespace gmf {
namespace {

TEST(Umbrellas, TorchAreasCompileTogetherAndAnswer) {
    const std::vector<std::string> expected = {"3dregnet", "dgr", "pointcn", "pointdsc"};
    EXPECT_EQ(models::backbone_names(), expected);
    EXPECT_TRUE(training::is_3dmatch_test_scene("7-scenes-redkitchen"));
    EXPECT_FALSE(training::is_3dmatch_test_scene("synth-scene-0"));
    EXPECT_EQ(experiments::study_names().size(), 6u);
    EXPECT_THROW(experiments::run_study("timing", {}), InvalidArgument);
}

}  // namespace
}  // namespace gmf
