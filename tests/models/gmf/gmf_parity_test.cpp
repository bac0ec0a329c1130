// SPDX-License-Identifier: MIT
// Parity with the reference GMF_PointDSC (spec §3–§4) on the fixture in
// ../shared/data/reference/gmf_pointdsc (its README gives the recipe and the tolerances): the
// reference's weights loaded by their names, the two PNGs through our preprocessing, then every
// stored stage — image features, F_i, block 0's LCPE and Fusion-2, the features, the logits, the
// seeds and the transforms — compared with its output.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "gmf/io/image.hpp"
#include "gmf/models/backbones/pointdsc.hpp"
#include "gmf/models/gmf/gmf.hpp"
#include "gmf/models/state_dict.hpp"
#include "models/parity_util.hpp"
#include "test_data.hpp"

namespace gmf::models {
namespace {

std::filesystem::path gmf_fixture_dir() { return test::reference_data("gmf_pointdsc"); }

PointDSCOptions gmf_parity_options(PointDSCEvaluation evaluation) {
    PointDSCOptions o;
    o.gmf(GMFOptions().enabled(true)).evaluation(evaluation);
    if (evaluation == PointDSCEvaluation::kTiled) {
        o.tiling().tile_rows = 96;   // 11 row tiles of β and of the attention
        o.tiling().key_block = 200;  // 5 key blocks per row
        o.solver().tile_elements = 30 * 1000;
    }
    return o;
}

// The fixture and one run of the port on it, shared by the suite: the dense (reference) form and
// the tiled form, both from the fixture's corr_pos and the PNGs decoded by gmf::io.
struct GMFParityFixture {
    std::map<std::string, torch::Tensor> ref;  // case_n1000.pt
    TensorDict weights;                        // weights.pt
    PointDSC model{nullptr};
    PointDSC tiled{nullptr};
    BackboneInput input;
    PointDSCInference run;
    PointDSCInference tiled_run;
};

const GMFParityFixture& gmf_parity_fixture() {
    static const std::unique_ptr<GMFParityFixture> fixture = [] {
        auto f = std::make_unique<GMFParityFixture>();
        const auto dir = gmf_fixture_dir();
        for (auto& [key, tensor] : read_tensor_dict(dir / "case_n1000.pt")) f->ref[key] = tensor;
        f->weights = read_tensor_dict(dir / "weights.pt");
        f->model = parity::load_model(gmf_parity_options(PointDSCEvaluation::kDense), f->weights);
        f->tiled = parity::load_model(gmf_parity_options(PointDSCEvaluation::kTiled), f->weights);
        f->input.src = f->ref.at("src_keypts");
        f->input.tgt = f->ref.at("tgt_keypts");
        f->input.corr = f->ref.at("corr_pos");
        // p = source view, q = target view (README).
        f->input.src_image = image_batch({io::read_color_image(dir / "p_image.png")});
        f->input.tgt_image = image_batch({io::read_color_image(dir / "q_image.png")});
        torch::NoGradGuard no_grad;
        f->run = f->model->infer_detailed(f->input);
        f->tiled_run = f->tiled->infer_detailed(f->input);
        return f;
    }();
    return *fixture;
}

class parity_gmf : public ::testing::Test {
   protected:
    void SetUp() override { GMF_REQUIRE_DATA(gmf_fixture_dir() / "case_n1000.pt"); }
    const GMFParityFixture& f() const { return gmf_parity_fixture(); }
    const torch::Tensor& ref(const std::string& key) const { return f().ref.at(key); }
    PointDSCImpl& model() const { return *f().model.ptr(); }

    void expect_close(const std::string& key, const torch::Tensor& actual) const {
        const parity::Diff d = parity::diff(actual, ref(key));
        std::printf("[parity_gmf] %-20s max_abs %.3g  max_abs/max|ref| %.3g\n", key.c_str(),
                    d.max_abs, d.normwise);
        EXPECT_LT(d.normwise, parity::kFeatureRtol) << key;
    }
};

TEST_F(parity_gmf, StateDictKeysAreTheReferenceNamesInItsOrder) {
    std::ifstream list(gmf_fixture_dir() / "weights_keys.txt");
    ASSERT_TRUE(list) << "cannot read weights_keys.txt";
    std::vector<std::string> expected;
    for (std::string line; std::getline(list, line);) {
        if (line.empty() || line[0] == '#') continue;
        expected.push_back(line.substr(0, line.find('\t')));
    }
    std::vector<std::string> actual;
    int64_t values = 0;
    for (const auto& [key, tensor] : state_dict(model())) {
        actual.push_back(key);
        if (tensor.is_floating_point()) values += tensor.numel();
    }
    EXPECT_EQ(actual.size(), 684u);
    EXPECT_EQ(actual, expected);
    EXPECT_EQ(values, 5431715);  // README: float32 values (parameters + BN running statistics)
}

// The PNGs through read_color_image + image_batch are exactly the reference's input tensors.
TEST_F(parity_gmf, ImagesDecodeToTheReferenceTensors) {
    EXPECT_TRUE(torch::equal(f().input.src_image, ref("p_image")));
    EXPECT_TRUE(torch::equal(f().input.tgt_image, ref("q_image")));
}

TEST_F(parity_gmf, ImageFeaturesAndFusionOneMatch) {
    torch::NoGradGuard no_grad;
    NonLocalNetImpl& enc = *model().encoder;
    expect_close("image_feat_p", enc.image_encoder->forward(f().input.src_image));
    expect_close("image_feat_q", enc.image_encoder->forward(f().input.tgt_image));
    expect_close("F_i", f().run.image_context);
    EXPECT_EQ(f().run.image_context.sizes(), (std::vector<int64_t>{1, 300, 128}));
}

TEST_F(parity_gmf, BlockZeroLcpeAndFusionTwoMatch) {
    torch::NoGradGuard no_grad;
    NonLocalNetImpl& enc = *model().encoder;
    const torch::Tensor pointcn0 =
        enc.pointcn[0]->forward(enc.layer0->forward(f().input.corr.permute({0, 2, 1})));
    expect_close("feat_pointcn0", pointcn0);
    NonLocalBlockImpl& block0 = *enc.nonlocal[0];
    const torch::Tensor& F_i = f().run.image_context;
    LCPEImpl& lcpe = *block0.fusion_layer_2->cpe;
    expect_close("block0_lcpe_q", lcpe.encode_query(pointcn0.permute({0, 2, 1})));
    expect_close("block0_lcpe_content", lcpe.encode_context(F_i));
    const torch::Tensor fusion2 = block0.fuse_image(pointcn0, F_i);  // [1, 128, N]
    expect_close("block0_fusion2_out", fusion2.permute({0, 2, 1}));
    expect_close("feat_block0", block0.forward(pointcn0, f().run.compatibility, F_i));
}

TEST_F(parity_gmf, FeaturesAndLogitsMatchWithinRtol) {
    expect_close("corr_features", f().run.features);
    expect_close("confidence_logits", f().run.logits);
}

// Rows of the per-seed outputs follow the order of `seeds` (an argsort of near-equal values), so
// they are matched by seed index; within a row, by neighbour index. The fixture's smallest kNN
// boundary gap is 1.3e-6 in 2 − 2 f̂ᵢ·f̂ⱼ (diagnostics.json), below what float32 features resolve
// (the reference's own float32 and float64 runs differ by 1e-5 in corr_features), so a seed's
// 40-neighbourhood may swap a point lying at the boundary: allowed only within kGMFKnnMargin of
// our own 40th distance, and such seeds' local outputs are not compared.
constexpr double kGMFKnnMargin = 1e-4;
// Each seed's hypothesis is a weighted SVD of its 40 neighbours, which amplifies the ~1e-5
// feature differences of a build whose kernels round differently from the reference's (AVX-512
// here vs the fixture's AVX2: 1.4e-5 measured); the final transform keeps parity::kTransformAtol.
constexpr double kGMFSeedTransformAtol = 1e-4;

TEST_F(parity_gmf, SeedsNeighboursAndHypothesesMatch) {
    const SeedSolution& s = f().run.sets.at(0);
    ASSERT_TRUE(s.valid) << s.reason;
    const std::vector<int64_t> ref_seeds = parity::ints(ref("seeds"));
    const std::vector<int64_t> seeds = parity::ints(s.seeds);
    ASSERT_EQ(parity::sorted(seeds), parity::sorted(ref_seeds));
    const torch::Tensor normed = f().run.normed_features[0].to(torch::kFloat64);
    double eig_abs = 0, trans_abs = 0, worst_swap = 0;
    int swapped = 0;
    for (size_t r = 0; r < ref_seeds.size(); ++r) {
        const auto row = static_cast<int64_t>(std::find(seeds.begin(), seeds.end(), ref_seeds[r]) -
                                              seeds.begin());
        const std::vector<int64_t> ref_knn = parity::ints(ref("seed_knn_idx")[0][r]);
        const std::vector<int64_t> knn = parity::ints(s.knn_idx[row]);
        if (parity::sorted(knn) != parity::sorted(ref_knn)) {
            ++swapped;
            // Our distances of the points in one set and not the other, against our 40th.
            const torch::Tensor dist = 2 - 2 * normed.matmul(normed[ref_seeds[r]]);
            const double boundary =
                std::get<0>(dist.topk(41, -1, /*largest=*/false))[40].item<double>();
            std::vector<int64_t> a = parity::sorted(knn), b = parity::sorted(ref_knn), diff;
            std::set_symmetric_difference(a.begin(), a.end(), b.begin(), b.end(),
                                          std::back_inserter(diff));
            for (int64_t j : diff) {
                const double gap = std::abs(dist[j].item<double>() - boundary);
                worst_swap = std::max(worst_swap, gap);
                EXPECT_LT(gap, kGMFKnnMargin)
                    << "seed " << ref_seeds[r] << ": neighbour " << j << " is not at the boundary";
            }
            continue;
        }
        std::vector<int64_t> perm;  // our position of each reference neighbour
        for (int64_t j : ref_knn) {
            perm.push_back(std::find(knn.begin(), knn.end(), j) - knn.begin());
        }
        const torch::Tensor p = torch::tensor(perm, torch::kInt64);
        eig_abs = std::max(
            eig_abs,
            parity::diff(s.leading_eig[row].index_select(0, p), ref("seed_leading_eig")[r]).max_abs);
        trans_abs =
            std::max(trans_abs, parity::diff(s.seed_trans[row], ref("seedwise_trans")[0][r]).max_abs);
        EXPECT_EQ(s.seed_fitness[row].item<float>(), ref("seedwise_fitness")[0][r].item<float>())
            << "fitness of seed " << ref_seeds[r];
    }
    std::printf(
        "[parity_gmf] seeds with a boundary swap in their 40-NN: %d of 100 (max |d − d_40| %.3g); "
        "others: seed_leading_eig max_abs %.3g, seedwise_trans max_abs %.3g\n",
        swapped, worst_swap, eig_abs, trans_abs);
    EXPECT_LE(swapped, 2);
    EXPECT_LT(eig_abs, 1e-4);
    EXPECT_LT(trans_abs, kGMFSeedTransformAtol);
    EXPECT_EQ(s.power_iterations, 10);  // diagnostics.json
}

TEST_F(parity_gmf, FinalTransformAndLabelsMatch) {
    const SeedSolution& s = f().run.sets.at(0);
    ASSERT_TRUE(s.valid) << s.reason;
    EXPECT_EQ(parity::ints(s.seeds)[static_cast<size_t>(s.best_seed)],
              parity::ints(ref("seeds"))[15]);  // diagnostics.json: best_seed_pos 15
    const parity::Diff initial = parity::diff(s.initial_trans, ref("initial_trans")[0]);
    const parity::Diff final = parity::diff(s.final_trans, ref("final_trans")[0]);
    std::printf("[parity_gmf] initial_trans max_abs %.3g, final_trans max_abs %.3g\n",
                initial.max_abs, final.max_abs);
    EXPECT_LT(initial.max_abs, parity::kTransformAtol);
    EXPECT_LT(final.max_abs, parity::kTransformAtol);
    EXPECT_EQ(s.refine_solves, 2);  // README: 2 least-squares solves ran
    EXPECT_EQ(parity::ints(s.initial_labels), parity::ints(ref("final_labels")[0]));
    EXPECT_EQ(s.initial_labels.sum().item<int64_t>(), 87);
    EXPECT_EQ(parity::ints(s.refined_labels), parity::ints(ref("refined_inlier_mask")[0]));
}

// The tiled form (the CPU inference default) takes the Fusion-2 hook too: the same tolerances and
// the same discrete outputs.
TEST_F(parity_gmf, TiledFormMatchesTheReference) {
    const PointDSCInference& t = f().tiled_run;
    ASSERT_TRUE(t.graph);
    EXPECT_GT(t.graph->tiles(0).size(), 1u);
    const parity::Diff features = parity::diff(t.features, ref("corr_features"));
    const parity::Diff logits = parity::diff(t.logits, ref("confidence_logits"));
    std::printf("[parity_gmf] tiled: corr_features %.3g, logits %.3g (max_abs/max|ref|)\n",
                features.normwise, logits.normwise);
    EXPECT_LT(features.normwise, parity::kFeatureRtol);
    EXPECT_LT(logits.normwise, parity::kFeatureRtol);
    const SeedSolution& s = t.sets.at(0);
    ASSERT_TRUE(s.valid) << s.reason;
    EXPECT_EQ(parity::sorted(parity::ints(s.seeds)), parity::sorted(parity::ints(ref("seeds"))));
    const parity::Diff final = parity::diff(s.final_trans, ref("final_trans")[0]);
    std::printf("[parity_gmf] tiled: final_trans max_abs %.3g\n", final.max_abs);
    EXPECT_LT(final.max_abs, parity::kTransformAtol);
    EXPECT_EQ(parity::ints(s.initial_labels), parity::ints(ref("final_labels")[0]));
    EXPECT_EQ(parity::ints(s.refined_labels), parity::ints(ref("refined_inlier_mask")[0]));
}

// From the end points (our float64-mean centring, not the fixture's corr_pos): the margins in
// diagnostics.json are far above the ~1e-6 input change, so every decision is the same.
TEST_F(parity_gmf, EndToEndFromPointsMakesTheSameDecisions) {
    torch::NoGradGuard no_grad;
    BackboneInput in = BackboneInput::from_points(ref("src_keypts"), ref("tgt_keypts"));
    in.src_image = f().input.src_image;
    in.tgt_image = f().input.tgt_image;
    const BackboneOutput out = model().infer(in);
    const parity::Diff logits = parity::diff(out.logits, ref("confidence_logits"));
    const parity::Diff final = parity::diff(out.T_tgt_src[0], ref("final_trans")[0]);
    std::printf("[parity_gmf] from points: logits %.3g (max_abs/max|ref|), final_trans %.3g\n",
                logits.normwise, final.max_abs);
    EXPECT_LT(logits.normwise, parity::kFeatureRtol);
    EXPECT_LT(final.max_abs, parity::kTransformAtol);
    EXPECT_EQ(parity::ints(out.inlier_mask[0]), parity::ints(ref("final_labels")[0]));
}

// A deep copy (Cloneable::clone, what a move to another device does) computes the same.
TEST_F(parity_gmf, CloneComputesTheSame) {
    auto copy = std::dynamic_pointer_cast<PointDSCImpl>(f().model->clone());
    ASSERT_TRUE(copy);
    copy->eval();
    // The per-block handles point into the copy's own ModuleDict (not at modules that clone()
    // replaced), and the copy shares no storage with the original.
    for (int64_t i = 0; i < 12; ++i) {
        const std::string n = std::to_string(i);
        EXPECT_EQ(copy->encoder->nonlocal[i].ptr(),
                  (*copy->encoder->blocks)["NonLocal_layer_" + n]);
        EXPECT_EQ(copy->encoder->pointcn[i].ptr(), (*copy->encoder->blocks)["PointCN_layer_" + n]);
    }
    EXPECT_NE(copy->encoder->nonlocal[0]->fusion_layer_2->cpe->proj_q->weight.data_ptr(),
              model().encoder->nonlocal[0]->fusion_layer_2->cpe->proj_q->weight.data_ptr());
    torch::NoGradGuard no_grad;
    const PointDSCInference run = copy->infer_detailed(f().input);
    EXPECT_TRUE(torch::equal(run.features, f().run.features));
    EXPECT_TRUE(torch::equal(run.sets.at(0).final_trans, f().run.sets.at(0).final_trans));
}

// Device-agnostic code: the same run on a GPU, where this LibTorch build has one.
TEST_F(parity_gmf, SameResultOnCuda) {
    if (!torch::cuda::is_available()) GTEST_SKIP() << "no CUDA device in this LibTorch build";
    at::globalContext().setAllowTF32CuBLAS(false);  // TF32 alone would exceed the tolerances
    at::globalContext().setAllowTF32CuDNN(false);
    const torch::Device cuda(torch::kCUDA);
    auto model = std::dynamic_pointer_cast<PointDSCImpl>(f().model->clone(cuda));
    ASSERT_TRUE(model);
    model->eval();
    BackboneInput in = f().input;
    in.src = in.src.to(cuda);
    in.tgt = in.tgt.to(cuda);
    in.corr = in.corr.to(cuda);
    in.src_image = in.src_image.to(cuda);
    in.tgt_image = in.tgt_image.to(cuda);
    torch::NoGradGuard no_grad;
    const PointDSCInference run = model->infer_detailed(in);
    const SeedSolution& s = run.sets.at(0);
    EXPECT_TRUE(s.final_trans.is_cuda());
    EXPECT_LT(parity::diff(run.image_context, ref("F_i")).normwise, parity::kFeatureRtol);
    EXPECT_LT(parity::diff(run.features, ref("corr_features")).normwise, parity::kFeatureRtol);
    EXPECT_LT(parity::diff(run.logits, ref("confidence_logits")).normwise, parity::kFeatureRtol);
    EXPECT_EQ(parity::sorted(parity::ints(s.seeds)), parity::sorted(parity::ints(ref("seeds"))));
    EXPECT_LT(parity::diff(s.final_trans, ref("final_trans")[0]).max_abs, parity::kTransformAtol);
    EXPECT_EQ(parity::ints(s.initial_labels), parity::ints(ref("final_labels")[0]));
}

}  // namespace
}  // namespace gmf::models
