// SPDX-License-Identifier: MIT
// Parity with the reference PointDSC (spec §4) on the fixture in
// ../shared/data/reference/pointdsc_3dmatch (its README gives the recipe and the tolerances):
// the reference's weights loaded by their names, then every stage compared with its output.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "gmf/models/backbones/pointdsc.hpp"
#include "gmf/models/state_dict.hpp"
#include "models/parity_util.hpp"
#include "test_data.hpp"

namespace gmf::models {
namespace {

// The fixture and one run of the port on it, shared by the suite (the forward takes ~0.1 s):
// the reference's dense form, and the memory-bounded tiled form (issue 3 item 7) with tiles small
// enough that every tiled stage runs over several tiles.
struct PointDSCParityFixture {
    std::map<std::string, torch::Tensor> ref;  // case_n1000.pt
    TensorDict weights;                        // weights.pt
    PointDSC model{nullptr};                   // PointDSCEvaluation::kDense
    PointDSC tiled{nullptr};                   // PointDSCEvaluation::kTiled
    BackboneInput input;
    PointDSCInference run;
    PointDSCInference tiled_run;
};

PointDSCOptions tiled_parity_options() {
    CompatibilityTiling tiling;
    tiling.tile_rows = 96;   // 11 row tiles of β and of the attention
    tiling.key_block = 200;  // 5 key blocks per row
    PointDSCOptions o;
    o.evaluation(PointDSCEvaluation::kTiled).tiling(tiling);
    o.solver().tile_elements = 30 * 1000;  // the 100 seeds' kNN and hypotheses in 4 tiles
    return o;
}

std::filesystem::path fixture_dir() { return test::reference_data("pointdsc_3dmatch"); }

const PointDSCParityFixture& parity_fixture() {
    static const std::unique_ptr<PointDSCParityFixture> fixture = [] {
        auto f = std::make_unique<PointDSCParityFixture>();
        for (auto& [key, tensor] : read_tensor_dict(fixture_dir() / "case_n1000.pt")) {
            f->ref[key] = tensor;
        }
        f->weights = read_tensor_dict(fixture_dir() / "weights.pt");
        // The reference's defaults for 3DMatch (the fixture's config.json and diagnostics.json).
        f->model = parity::load_model(PointDSCOptions().evaluation(PointDSCEvaluation::kDense),
                                      f->weights);
        f->tiled = parity::load_model(tiled_parity_options(), f->weights);
        f->input.src = f->ref.at("src_keypts");
        f->input.tgt = f->ref.at("tgt_keypts");
        f->input.corr = f->ref.at("corr_pos");
        torch::NoGradGuard no_grad;
        f->run = f->model->infer_detailed(f->input);
        f->tiled_run = f->tiled->infer_detailed(f->input);
        return f;
    }();
    return *fixture;
}

class parity_pointdsc : public ::testing::Test {
   protected:
    void SetUp() override { GMF_REQUIRE_DATA(fixture_dir() / "case_n1000.pt"); }
    const PointDSCParityFixture& f() const { return parity_fixture(); }
    const torch::Tensor& ref(const std::string& key) const { return f().ref.at(key); }
};

TEST_F(parity_pointdsc, StateDictKeysAreTheReferenceNamesInItsOrder) {
    std::ifstream list(fixture_dir() / "weights_keys.txt");
    ASSERT_TRUE(list) << "cannot read weights_keys.txt";
    std::vector<std::string> expected;
    for (std::string line; std::getline(list, line);) {
        if (line.empty() || line[0] == '#') continue;
        expected.push_back(line.substr(0, line.find('\t')));
    }
    std::vector<std::string> actual;
    for (const auto& item : state_dict(*f().model)) actual.push_back(item.first);
    EXPECT_EQ(actual.size(), 358u);
    EXPECT_EQ(actual, expected);
}

TEST_F(parity_pointdsc, CentredInputMatchesTheReference) {
    const BackboneInput in = BackboneInput::from_points(ref("src_keypts"), ref("tgt_keypts"));
    // The reference's mean is numpy's float32 sum down axis 0, accumulated row by row (~1e-3
    // error on a sum of ~1500); ours is rounded from float64, so they differ by a few 1e-6.
    const parity::Diff d = parity::diff(in.corr, ref("corr_pos"));
    std::printf("[parity] corr_pos from points max_abs %.3g\n", d.max_abs);
    EXPECT_LT(d.max_abs, 1e-5);
}

// The whole path from the end points (our centring, not the fixture's corr_pos) still lands on
// the same decisions: the margins in diagnostics.json are far above a 1e-6 input change.
TEST_F(parity_pointdsc, EndToEndFromPointsMakesTheSameDecisions) {
    torch::NoGradGuard no_grad;
    const BackboneInput in = BackboneInput::from_points(ref("src_keypts"), ref("tgt_keypts"));
    const PointDSCInference run = f().model.ptr()->infer_detailed(in);
    const parity::Diff features = parity::diff(run.features, ref("corr_features"));
    const parity::Diff logits = parity::diff(run.logits, ref("confidence_logits"));
    const SeedSolution& s = run.sets.at(0);
    const parity::Diff final = parity::diff(s.final_trans, ref("final_trans")[0]);
    std::printf(
        "[parity] from points: corr_features %.3g, logits %.3g (max_abs/max|ref|), "
        "final_trans max_abs %.3g\n",
        features.normwise, logits.normwise, final.max_abs);
    EXPECT_LT(features.normwise, parity::kFeatureRtol);
    EXPECT_LT(logits.normwise, parity::kFeatureRtol);
    EXPECT_EQ(parity::sorted(parity::ints(s.seeds)), parity::sorted(parity::ints(ref("seeds"))));
    EXPECT_LT(final.max_abs, parity::kTransformAtol);
    EXPECT_EQ(parity::ints(s.initial_labels), parity::ints(ref("final_labels")[0]));
    EXPECT_EQ(parity::ints(s.refined_labels), parity::ints(ref("refined_inlier_mask")[0]));
}

TEST_F(parity_pointdsc, SpatialCompatibilityMatches) {
    const parity::Diff d = parity::diff(f().run.compatibility[0], ref("corr_compatibility")[0]);
    std::printf("[parity] corr_compatibility max_abs %.3g\n", d.max_abs);
    EXPECT_LT(d.max_abs, 1e-5);
}

TEST_F(parity_pointdsc, FeaturesAndLogitsMatchWithinRtol) {
    PointDSCImpl& m = *f().model.ptr();
    torch::NoGradGuard no_grad;
    const torch::Tensor corr = f().input.corr.permute({0, 2, 1});
    const torch::Tensor layer0 = m.encoder->layer0->forward(corr);
    const torch::Tensor pointcn0 = m.encoder->pointcn[0]->forward(layer0);
    const torch::Tensor block0 = m.encoder->nonlocal[0]->forward(pointcn0, f().run.compatibility);
    const std::vector<std::pair<std::string, torch::Tensor>> stages = {
        {"feat_layer0", layer0},
        {"feat_pointcn0", pointcn0},
        {"feat_block0", block0},
        {"corr_features", f().run.features},
        {"confidence_logits", f().run.logits},
    };
    for (const auto& [key, actual] : stages) {
        const parity::Diff d = parity::diff(actual, ref(key));
        std::printf("[parity] %-17s max_abs %.3g  max_abs/max|ref| %.3g\n", key.c_str(), d.max_abs,
                    d.normwise);
        EXPECT_LT(d.normwise, parity::kFeatureRtol) << key;
    }
}

TEST_F(parity_pointdsc, SeedsAreTheSameSet) {
    const SeedSolution& s = f().run.sets.at(0);
    ASSERT_TRUE(s.valid) << s.reason;
    EXPECT_EQ(s.seeds.size(0), 100);
    EXPECT_EQ(parity::sorted(parity::ints(s.seeds)), parity::sorted(parity::ints(ref("seeds"))));
}

// Rows of the per-seed outputs follow the order of `seeds`, which is an argsort of near-equal
// values (README), so they are matched by seed index; within a row, by neighbour index.
TEST_F(parity_pointdsc, NeighbourhoodsSpectralWeightsAndHypothesesMatch) {
    const SeedSolution& s = f().run.sets.at(0);
    ASSERT_TRUE(s.valid) << s.reason;
    const std::vector<int64_t> ref_seeds = parity::ints(ref("seeds"));
    const std::vector<int64_t> seeds = parity::ints(s.seeds);
    ASSERT_EQ(seeds.size(), ref_seeds.size());
    double M_abs = 0, eig_abs = 0, trans_abs = 0;
    for (size_t r = 0; r < ref_seeds.size(); ++r) {
        const auto at = std::find(seeds.begin(), seeds.end(), ref_seeds[r]);
        ASSERT_NE(at, seeds.end()) << "reference seed " << ref_seeds[r] << " not picked";
        const auto row = static_cast<int64_t>(at - seeds.begin());
        const std::vector<int64_t> ref_knn = parity::ints(ref("seed_knn_idx")[0][r]);
        const std::vector<int64_t> knn = parity::ints(s.knn_idx[row]);
        ASSERT_EQ(parity::sorted(knn), parity::sorted(ref_knn)) << "neighbours of seed " << ref_seeds[r];
        std::vector<int64_t> perm;  // our position of each reference neighbour
        for (int64_t j : ref_knn) {
            perm.push_back(std::find(knn.begin(), knn.end(), j) - knn.begin());
        }
        const torch::Tensor p = torch::tensor(perm, torch::kInt64);
        const torch::Tensor M = s.local_M[row].index_select(0, p).index_select(1, p);
        M_abs = std::max(M_abs, parity::diff(M, ref("seed_knn_M")[r]).max_abs);
        eig_abs = std::max(
            eig_abs,
            parity::diff(s.leading_eig[row].index_select(0, p), ref("seed_leading_eig")[r]).max_abs);
        trans_abs = std::max(trans_abs,
                             parity::diff(s.seed_trans[row], ref("seedwise_trans")[0][r]).max_abs);
        EXPECT_EQ(s.seed_fitness[row].item<float>(), ref("seedwise_fitness")[0][r].item<float>())
            << "fitness of seed " << ref_seeds[r];
    }
    std::printf("[parity] seed_knn_M max_abs %.3g, seed_leading_eig %.3g, seedwise_trans %.3g\n",
                M_abs, eig_abs, trans_abs);
    EXPECT_LT(M_abs, 1e-4);
    EXPECT_LT(eig_abs, 1e-4);
    EXPECT_LT(trans_abs, parity::kTransformAtol);
    EXPECT_EQ(s.power_iterations, 10);  // diagnostics.json: the early exit did not fire
}

TEST_F(parity_pointdsc, FinalTransformAndInlierMaskMatch) {
    const SeedSolution& s = f().run.sets.at(0);
    ASSERT_TRUE(s.valid) << s.reason;
    EXPECT_EQ(parity::ints(s.seeds)[static_cast<size_t>(s.best_seed)],
              parity::ints(ref("seeds"))[24]);  // diagnostics.json: best_seed_pos 24
    const parity::Diff initial = parity::diff(s.initial_trans, ref("initial_trans")[0]);
    const parity::Diff final = parity::diff(s.final_trans, ref("final_trans")[0]);
    std::printf("[parity] initial_trans max_abs %.3g, final_trans max_abs %.3g\n", initial.max_abs,
                final.max_abs);
    EXPECT_LT(initial.max_abs, parity::kTransformAtol);
    EXPECT_LT(final.max_abs, parity::kTransformAtol);
    EXPECT_EQ(s.refine_solves, 2);  // README: 2 weighted least-squares solves ran

    // final_labels is the reference's mask (best hypothesis, before post-refinement): 83 ones.
    EXPECT_EQ(parity::ints(s.initial_labels), parity::ints(ref("final_labels")[0]));
    EXPECT_EQ(s.initial_labels.sum().item<int64_t>(), 83);
    EXPECT_EQ(parity::ints(s.refined_labels), parity::ints(ref("refined_inlier_mask")[0]));
}

// The full similarity M (training's spectral-matching input) agrees with the reference's local
// matrices: M restricted to a seed's neighbours, times β there, is seed_knn_M.
TEST_F(parity_pointdsc, FeatureSimilarityRestrictsToTheLocalMatrices) {
    torch::NoGradGuard no_grad;
    const torch::Tensor M = feature_similarity(f().run.normed_features, f().model->sigma)[0];
    const torch::Tensor beta = f().run.compatibility[0];
    double worst = 0;
    for (int64_t r = 0; r < ref("seeds").size(1); ++r) {
        const torch::Tensor idx = ref("seed_knn_idx")[0][r];
        torch::Tensor local = M.index_select(0, idx).index_select(1, idx) *
                              beta.index_select(0, idx).index_select(1, idx);
        worst = std::max(worst, parity::diff(local, ref("seed_knn_M")[r]).max_abs);
    }
    std::printf("[parity] feature_similarity ⊙ β vs seed_knn_M max_abs %.3g\n", worst);
    EXPECT_LT(worst, 1e-5);
    EXPECT_EQ(M.diagonal().abs().max().item<float>(), 0.0f);
}

// The tiled form (row tiles of β, the exact sparse attention, row-wise NMS, tiled seed stages)
// against the reference: the same tolerances and the same discrete outputs as the dense form.
TEST_F(parity_pointdsc, TiledFormMatchesTheReference) {
    const PointDSCInference& t = f().tiled_run;
    ASSERT_TRUE(t.graph);
    EXPECT_GT(t.graph->tiles(0).size(), 1u);
    EXPECT_EQ(t.graph->dense_tiles(), 0);  // ~8 % of β is non-zero: all tiles are sparse
    const parity::Diff beta = parity::diff(t.graph->to_dense()[0], ref("corr_compatibility")[0]);
    const parity::Diff features = parity::diff(t.features, ref("corr_features"));
    const parity::Diff logits = parity::diff(t.logits, ref("confidence_logits"));
    std::printf(
        "[parity] tiled: β density %.4f max_abs %.3g; corr_features %.3g, logits %.3g "
        "(max_abs/max|ref|)\n",
        t.graph->density(), beta.max_abs, features.normwise, logits.normwise);
    EXPECT_EQ(beta.max_abs, 0.0);
    EXPECT_LT(features.normwise, parity::kFeatureRtol);
    EXPECT_LT(logits.normwise, parity::kFeatureRtol);

    const SeedSolution& s = t.sets.at(0);
    ASSERT_TRUE(s.valid) << s.reason;
    EXPECT_EQ(parity::sorted(parity::ints(s.seeds)), parity::sorted(parity::ints(ref("seeds"))));
    EXPECT_EQ(parity::ints(s.seeds)[static_cast<size_t>(s.best_seed)], parity::ints(ref("seeds"))[24]);
    const std::vector<int64_t> ref_seeds = parity::ints(ref("seeds"));
    const std::vector<int64_t> seeds = parity::ints(s.seeds);
    for (size_t r = 0; r < ref_seeds.size(); ++r) {
        const auto row = std::find(seeds.begin(), seeds.end(), ref_seeds[r]) - seeds.begin();
        EXPECT_EQ(parity::sorted(parity::ints(s.knn_idx[row])), parity::sorted(parity::ints(ref("seed_knn_idx")[0][r])));
        EXPECT_EQ(s.seed_fitness[row].item<float>(), ref("seedwise_fitness")[0][r].item<float>());
    }
    const parity::Diff initial = parity::diff(s.initial_trans, ref("initial_trans")[0]);
    const parity::Diff final = parity::diff(s.final_trans, ref("final_trans")[0]);
    std::printf("[parity] tiled: initial_trans max_abs %.3g, final_trans max_abs %.3g\n",
                initial.max_abs, final.max_abs);
    EXPECT_LT(initial.max_abs, parity::kTransformAtol);
    EXPECT_LT(final.max_abs, parity::kTransformAtol);
    EXPECT_EQ(parity::ints(s.initial_labels), parity::ints(ref("final_labels")[0]));
    EXPECT_EQ(parity::ints(s.refined_labels), parity::ints(ref("refined_inlier_mask")[0]));
}

// Dense and tiled forms side by side: within rtol on the continuous outputs, identical on every
// discrete one (seeds as a set, each seed's neighbours and fitness, the best seed, the labels).
TEST_F(parity_pointdsc, TiledAndDenseFormsAgree) {
    const PointDSCInference& d = f().run;
    const PointDSCInference& t = f().tiled_run;
    const parity::Diff features = parity::diff(t.features, d.features);
    const parity::Diff logits = parity::diff(t.logits, d.logits);
    std::printf("[parity] tiled vs dense: features %.3g, logits %.3g (max_abs/max|dense|)\n",
                features.normwise, logits.normwise);
    EXPECT_LT(features.normwise, parity::kFeatureRtol);
    EXPECT_LT(logits.normwise, parity::kFeatureRtol);
    const SeedSolution& a = d.sets.at(0);
    const SeedSolution& b = t.sets.at(0);
    const std::vector<int64_t> seeds_a = parity::ints(a.seeds);
    const std::vector<int64_t> seeds_b = parity::ints(b.seeds);
    ASSERT_EQ(parity::sorted(seeds_a), parity::sorted(seeds_b));
    for (size_t r = 0; r < seeds_a.size(); ++r) {
        const auto row = std::find(seeds_b.begin(), seeds_b.end(), seeds_a[r]) - seeds_b.begin();
        EXPECT_EQ(parity::sorted(parity::ints(a.knn_idx[static_cast<int64_t>(r)])),
                  parity::sorted(parity::ints(b.knn_idx[row])));
        EXPECT_EQ(a.seed_fitness[static_cast<int64_t>(r)].item<float>(),
                  b.seed_fitness[row].item<float>());
    }
    EXPECT_EQ(seeds_a[static_cast<size_t>(a.best_seed)], seeds_b[static_cast<size_t>(b.best_seed)]);
    EXPECT_EQ(parity::ints(a.initial_labels), parity::ints(b.initial_labels));
    EXPECT_EQ(parity::ints(a.refined_labels), parity::ints(b.refined_labels));
    EXPECT_EQ(a.refine_solves, b.refine_solves);
}

// kAuto under NoGradGuard on the CPU is the tiled form: what `gmf evaluate` runs.
TEST_F(parity_pointdsc, AutoEvaluationIsTiledAtInference) {
    PointDSC model{PointDSCOptions()};
    load_state_dict(*model, f().weights, "weights.pt");
    model->eval();
    torch::NoGradGuard no_grad;
    EXPECT_TRUE(model->uses_tiled(f().input));
    const BackboneOutput out = model->infer(f().input);
    EXPECT_LT(parity::diff(out.logits, ref("confidence_logits")).normwise, parity::kFeatureRtol);
    EXPECT_LT(parity::diff(out.T_tgt_src[0], ref("final_trans")[0]).max_abs, parity::kTransformAtol);
    EXPECT_EQ(parity::ints(out.inlier_mask[0]), parity::ints(ref("final_labels")[0]));
}

// The training step as the reference trains (train mode, so batch statistics in every BN; BCE on
// the logits + the SM loss on M; libs/loss.py at the fixture's commit): the same losses and the
// same gradients. Reference values: the fixture's models/PointDSC.py with weights.pt, model.train(),
// BCEWithLogitsLoss + MSELoss(M, inlier pairs, diagonal 0), backward, under Debian's python3-torch
// 1.13.1 (2 threads). The head's and σ's gradients come out bit for bit; deeper layers' within
// float32 rounding, amplified by the random weights' ~10⁵ gradients at layer0 (docs/training.md
// "Is the training step the reference's?").
TEST_F(parity_pointdsc, TrainingStepLossesAndGradientsMatchTheReference) {
    PointDSC model{PointDSCOptions().evaluation(PointDSCEvaluation::kDense)};
    load_state_dict(*model, f().weights, "weights.pt");
    model->train();
    const BackboneOutput out = model->forward(f().input);
    const torch::Tensor labels = ref("gt_labels").reshape({1, -1}).to(torch::kFloat32);
    const torch::Tensor bce = torch::binary_cross_entropy_with_logits(out.logits, labels);
    torch::Tensor pairs = labels.unsqueeze(2) * labels.unsqueeze(1);
    pairs = pairs * (1 - torch::eye(pairs.size(1))).unsqueeze(0);
    const torch::Tensor sm = torch::mse_loss(out.similarity, pairs);
    EXPECT_NEAR(bce.item<double>(), 0.5244961977005005, 1e-6);
    EXPECT_NEAR(sm.item<double>(), 0.5790200233459473, 1e-6);
    (bce + sm).backward();
    const auto norm = [&](const std::string& name) {
        return model->named_parameters()[name].grad().to(torch::kFloat64).norm().item<double>();
    };
    EXPECT_NEAR(norm("sigma"), 0.5426453351974487, 1e-6);
    EXPECT_NEAR(norm("classification.0.weight"), 0.35840295375819264, 1e-6);
    EXPECT_NEAR(norm("classification.4.weight"), 0.24814362222331934, 1e-6);
    EXPECT_NEAR(norm("classification.4.bias"), 0.3099035322666168, 1e-6);
    EXPECT_NEAR(norm("encoder.blocks.NonLocal_layer_11.projection_q.weight"), 0.13081293112380368,
                1e-5 * 0.1308);
    EXPECT_NEAR(norm("encoder.blocks.PointCN_layer_5.0.weight"), 566.0568745616725, 1e-5 * 566.06);
    EXPECT_NEAR(norm("encoder.layer0.weight"), 331025.8384387491, 1e-5 * 331025.84);
}

// Device-agnostic code: the same run on a GPU, where this LibTorch build has one.
TEST_F(parity_pointdsc, SameResultOnCuda) {
    if (!torch::cuda::is_available()) GTEST_SKIP() << "no CUDA device in this LibTorch build";
    at::globalContext().setAllowTF32CuBLAS(false);  // TF32 alone would exceed the tolerances
    at::globalContext().setAllowTF32CuDNN(false);
    const torch::Device cuda(torch::kCUDA);
    auto model = std::dynamic_pointer_cast<PointDSCImpl>(f().model->clone(cuda));
    ASSERT_TRUE(model);
    model->eval();
    BackboneInput in;
    in.src = f().input.src.to(cuda);
    in.tgt = f().input.tgt.to(cuda);
    in.corr = f().input.corr.to(cuda);
    torch::NoGradGuard no_grad;
    const PointDSCInference run = model->infer_detailed(in);
    const SeedSolution& s = run.sets.at(0);
    EXPECT_TRUE(s.final_trans.is_cuda());
    EXPECT_LT(parity::diff(run.features, ref("corr_features")).normwise, parity::kFeatureRtol);
    EXPECT_LT(parity::diff(run.logits, ref("confidence_logits")).normwise, parity::kFeatureRtol);
    EXPECT_EQ(parity::sorted(parity::ints(s.seeds)), parity::sorted(parity::ints(ref("seeds"))));
    EXPECT_LT(parity::diff(s.final_trans, ref("final_trans")[0]).max_abs, parity::kTransformAtol);
    EXPECT_EQ(parity::ints(s.initial_labels), parity::ints(ref("final_labels")[0]));
}

TEST_F(parity_pointdsc, InferReturnsTheSolverResult) {
    torch::NoGradGuard no_grad;
    const BackboneOutput out = f().model.ptr()->infer(f().input);
    ASSERT_EQ(out.status.size(), 1u);
    EXPECT_TRUE(out.status[0].valid);
    EXPECT_LT(parity::diff(out.T_tgt_src[0], ref("final_trans")[0]).max_abs, parity::kTransformAtol);
    EXPECT_EQ(parity::ints(out.inlier_mask[0]), parity::ints(ref("final_labels")[0]));
    EXPECT_LT(parity::diff(out.logits, ref("confidence_logits")).normwise, parity::kFeatureRtol);
}

}  // namespace
}  // namespace gmf::models
