// SPDX-License-Identifier: MIT
// The Backbone interface (models/backbone.hpp) carries what training and inference set on a model
// without knowing which one it is: the inference options reach the backbones that have them and
// no others, and each backbone's training transform is its own.
#include "gmf/models/backbone.hpp"

#include <gtest/gtest.h>

#include "gmf/models/backbones/dgr.hpp"
#include "gmf/models/backbones/regnet3d.hpp"
#include "models/cube_correspondences.hpp"
#include "models/small_backbone_config.hpp"

namespace gmf::models {
namespace {

BackboneConfig backbone_interface_small() { return test::small_backbone_config(2, 8); }

TEST(BackboneInterface, InferenceOptionsReachTheBackbonesThatHaveThem) {
    InferenceOptions off;
    off.dgr_safeguard = false;
    off.regnet3d_solver = RegNet3DSolver::kWeightedSVD;

    const auto dgr = make_backbone("dgr", backbone_interface_small());
    EXPECT_TRUE(dgr->inference_options().dgr_safeguard);  // DGR (s.g) by default
    dgr->configure_inference(off);
    EXPECT_FALSE(dynamic_cast<DGRImpl&>(*dgr).options.safeguard());
    EXPECT_FALSE(dgr->inference_options().dgr_safeguard);
    // What DGR does not have stays at its default in what it reports.
    EXPECT_EQ(dgr->inference_options().regnet3d_solver, RegNet3DSolver::kRegression);

    const auto regnet = make_backbone("3dregnet", backbone_interface_small());
    EXPECT_EQ(regnet->inference_options().regnet3d_solver, RegNet3DSolver::kRegression);
    regnet->configure_inference(off);
    EXPECT_EQ(dynamic_cast<RegNet3DImpl&>(*regnet).options.solver(), RegNet3DSolver::kWeightedSVD);

    // A backbone without either takes them and reports the defaults.
    const auto pointcn = make_backbone("pointcn", backbone_interface_small());
    pointcn->configure_inference(off);
    EXPECT_TRUE(pointcn->inference_options().dgr_safeguard);
}

TEST(BackboneInterface, EachBackboneTrainsThroughItsOwnTransform) {
    const auto sets = test_sets::cube_correspondences(2, 64, 0.5, 4);
    const BackboneInput in = BackboneInput::from_points(sets.src, sets.tgt);

    // The default: the logit-weighted SVD.
    const auto pointcn = make_backbone("pointcn", backbone_interface_small());
    const BackboneOutput pc = pointcn->forward(in);
    EXPECT_TRUE(
        torch::equal(pointcn->training_transform(in, pc), weighted_svd_transform(in, pc.logits)));
    EXPECT_FALSE(pointcn->training_weight_sum(pc).defined());

    // 3DRegNet: its regressed pose while that is its solver, else the default.
    const auto regnet = make_backbone("3dregnet", backbone_interface_small());
    const BackboneOutput rg = regnet->forward(in);
    EXPECT_TRUE(torch::equal(regnet->training_transform(in, rg), rg.T_regressed));
    InferenceOptions svd;
    svd.regnet3d_solver = RegNet3DSolver::kWeightedSVD;
    regnet->configure_inference(svd);
    EXPECT_TRUE(
        torch::equal(regnet->training_transform(in, rg), weighted_svd_transform(in, rg.logits)));

    // PointDSC: a proper rigid transform per set, through which the logits' gradient flows.
    const auto dsc = make_backbone("pointdsc", backbone_interface_small());
    const BackboneOutput ds = dsc->forward(in);
    const torch::Tensor T = dsc->training_transform(in, ds);
    ASSERT_EQ(T.sizes(), (std::vector<int64_t>{2, 4, 4}));
    const torch::Tensor R = T.slice(1, 0, 3).slice(2, 0, 3);
    EXPECT_NEAR(torch::det(R[0]).item<double>(), 1.0, 1e-4);
    EXPECT_TRUE(T.requires_grad());
}

}  // namespace
}  // namespace gmf::models
