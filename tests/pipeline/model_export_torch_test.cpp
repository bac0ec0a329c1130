// SPDX-License-Identifier: MIT
// export_model: a trained checkpoint rounded to float16 is half the size, loads with
// load_backbone, and gives nearly the float32 logits and the same transforms; bad input is refused
// with the reason. Also DGR's safeguard switch of the learned estimator.
#include "gmf/pipeline/model_export.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "gmf/core/error.hpp"
#include "gmf/models/backbone.hpp"
#include "gmf/training/checkpoint.hpp"
#include "gmf/pipeline/learned_estimator.hpp"
#include "gmf/training/trainer.hpp"
#include "models/small_backbone_config.hpp"
#include "test_data.hpp"
#include "training/training_fixtures.hpp"

namespace gmf::pipeline {
namespace {

using namespace gmf::training;

using ::testing::HasSubstr;

// A pointdsc trained for a few steps (so its weights are not the initialisation's).
std::filesystem::path trained_pointdsc(const std::filesystem::path& dir) {
    TrainOptions o = fixtures::tiny_options("pointdsc", dir);
    o.backbone.num_channels = 32;
    const TrainResult r =
        train_on(o, fixtures::synthetic_pairs(8, 96, 0.5, 31), fixtures::synthetic_pairs(2, 96, 0.5, 32));
    return r.best;
}

TEST(ModelExport, Float16HalvesTheFileAndKeepsTheModel) {
    const auto dir = test::scratch_dir();
    const auto ckpt = trained_pointdsc(dir / "run");
    const auto half = dir / "pointdsc.pt";
    const ExportResult r = export_model(ckpt, half);
    EXPECT_GT(r.tensors, 10u);
    EXPECT_GT(r.parameters, 5000u);
    EXPECT_GT(r.max_rounding_error, 0.0);   // it did round
    EXPECT_LT(r.max_rounding_error, 1e-2);  // float16 keeps ~3 significant digits
    const ExportResult full = export_model(ckpt, dir / "pointdsc32.pt", {"float32", true});
    EXPECT_EQ(full.max_rounding_error, 0.0);
    // Each float value takes 2 bytes instead of 4 (the file's pickle framing and meta stay).
    EXPECT_GT(static_cast<double>(full.bytes) - static_cast<double>(r.bytes),
              1.8 * static_cast<double>(r.parameters));

    const Checkpoint ck = read_checkpoint(half);
    EXPECT_EQ(ck.meta.at("precision"), "float16");
    EXPECT_TRUE(ck.optimizer.empty());
    EXPECT_TRUE(ck.meta.contains("history"));

    // The float16 model's logits are the float32 model's to within float16's rounding.
    auto a = load_backbone("pointdsc", ckpt);
    auto b = load_backbone("pointdsc", half);
    const auto pairs = fixtures::synthetic_pairs(2, 300, 0.3, 33);
    torch::NoGradGuard ng;
    for (const auto& p : pairs) {
        const auto in = models::BackboneInput::from_correspondences(p.correspondences);
        const auto la = a->forward(in).logits, lb = b->forward(in).logits;
        const double diff = (la - lb).abs().max().item<double>();
        const double scale = la.abs().max().item<double>();
        EXPECT_LT(diff, 0.02 * std::max(1.0, scale)) << "logit scale " << scale;
    }
    // And the estimators agree on the transform.
    LearnedEstimatorOptions oa, ob;
    oa.model = ob.model = "pointdsc";
    oa.weights = ckpt;
    ob.weights = half;
    oa.threads = ob.threads = 1;
    const auto ea = make_learned_estimator(oa), eb = make_learned_estimator(ob);
    for (const auto& p : pairs) {
        const auto ra = ea(p.correspondences), rb = eb(p.correspondences);
        ASSERT_EQ(ra.valid, rb.valid);
        if (ra.valid) {
            EXPECT_LT((ra.T_tgt_src - rb.T_tgt_src).cwiseAbs().maxCoeff(), 1e-3);
        }
    }
}

TEST(ModelExport, RefusesPlainDictsAndValuesOutsideFloat16) {
    const auto dir = test::scratch_dir();
    auto m = models::make_backbone("pointcn", test::small_backbone_config(2, 16));
    models::save_state_dict(m->module(), dir / "plain.pt");
    try {
        export_model(dir / "plain.pt", dir / "out.pt");
        FAIL() << "no error";
    } catch (const InvalidArgument& e) {
        EXPECT_THAT(e.what(), HasSubstr("plain state dict"));
    }
    models::TensorDict big = models::state_dict(m->module());
    big.front().second = big.front().second.clone().fill_(1e6);
    write_checkpoint(dir / "big.pt", big, nlohmann::json{{"model", "pointcn"}});
    try {
        export_model(dir / "big.pt", dir / "out.pt");
        FAIL() << "no error";
    } catch (const InvalidArgument& e) {
        EXPECT_THAT(e.what(), HasSubstr(big.front().first));
        EXPECT_THAT(e.what(), HasSubstr("float16"));
    }
    EXPECT_FALSE(std::filesystem::exists(dir / "out.pt"));
    EXPECT_THROW(export_model(dir / "big.pt", dir / "o.pt", {"bfloat16", true}), InvalidArgument);
}

// DGR (s.g) runs RANSAC when the weights are too few; without the safeguard the network's own
// weighted Procrustes answers. An untrained DGR on 50%-inlier sets: the safeguard registers them.
TEST(LearnedEstimator, DGRSafeguardSwitch) {
    const auto dir = test::scratch_dir();
    TrainOptions o = fixtures::tiny_options("dgr", dir / "run");
    o.backbone.num_channels = 8;
    o.epochs = 1;
    o.steps_per_epoch = 1;
    const TrainResult r =
        train_on(o, fixtures::synthetic_pairs(4, 96, 0.5, 41), fixtures::synthetic_pairs(2, 96, 0.5, 42));
    LearnedEstimatorOptions sg, plain;
    sg.model = plain.model = "dgr";
    sg.weights = plain.weights = r.last;
    sg.threads = plain.threads = 1;
    plain.backbone.inference.dgr_safeguard = false;
    const auto e_sg = make_learned_estimator(sg), e_plain = make_learned_estimator(plain);
    int sg_ok = 0, differ = 0;
    for (const auto& p : fixtures::synthetic_pairs(3, 150, 0.5, 43)) {
        const auto a = e_sg(p.correspondences), b = e_plain(p.correspondences);
        // 150 weights sum below max(200, 7.5): every set goes to RANSAC with the safeguard.
        if (a.valid && (a.T_tgt_src - p.T_gt).cwiseAbs().maxCoeff() < 0.05) ++sg_ok;
        if (!b.valid || (a.T_tgt_src - b.T_tgt_src).cwiseAbs().maxCoeff() > 1e-6) ++differ;
    }
    EXPECT_EQ(sg_ok, 3);
    EXPECT_EQ(differ, 3);
}

}  // namespace
}  // namespace gmf::pipeline
