// SPDX-License-Identifier: MIT
// GMF's building blocks on their own (spec §3): the fusion layer against a hand-written formula,
// LCPE, the ResNet34 trunk's names and shapes, loading torchvision weights (plain dict,
// TorchScript, the OrderedDict diagnosis), freezing, image preprocessing, and the NonLocal hook
// leaving plain PointDSC unchanged.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <torch/script.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "gmf/core/error.hpp"
#include "gmf/models/backbones/pointdsc.hpp"
#include "gmf/models/gmf/gmf.hpp"
#include "gmf/models/state_dict.hpp"
#include "test_data.hpp"
#include "models/torch_save_bytes.hpp"

namespace gmf::models {
namespace {

using ::testing::HasSubstr;

double gmf_max_abs(const torch::Tensor& a, const torch::Tensor& b) {
    return (a.to(torch::kFloat64) - b.to(torch::kFloat64)).abs().max().item<double>();
}

// Every parameter and buffer set to seeded random values (BN variances positive).
void gmf_randomize(torch::nn::Module& m, uint64_t seed) {
    torch::manual_seed(seed);
    torch::NoGradGuard no_grad;
    for (auto& [key, t] : state_dict(m)) {
        if (!t.is_floating_point()) continue;
        if (key.find("running_var") != std::string::npos) {
            t.uniform_(0.5, 1.5);
        } else {
            t.normal_(0.0, 0.2);
        }
    }
}

std::string gmf_error_of(const std::function<void()>& f) {
    try {
        f();
    } catch (const std::exception& e) {
        return e.what();
    }
    return "(no error)";
}

// ---- fusion layer -------------------------------------------------------------------------

// The fusion layer written out with plain tensor ops from spec §3, one head.
torch::Tensor gmf_fusion_formula(FusionLayerImpl& f, const torch::Tensor& ctx0,
                                 const torch::Tensor& x0) {
    namespace F = torch::nn::functional;
    torch::Tensor x = x0;
    torch::Tensor ctx = ctx0;
    if (f.cpe) {
        const auto lcpe = [](const torch::Tensor& t, torch::nn::Conv1d& conv) {
            return t +
                   F::conv1d(t.permute({0, 2, 1}), conv->weight,
                             F::Conv1dFuncOptions().bias(conv->bias).padding(1).groups(t.size(2)))
                       .permute({0, 2, 1});
        };
        x = lcpe(x, f.cpe->proj_q);
        ctx = lcpe(ctx, f.cpe->proj_content);
    }
    PreNormAttentionImpl& pa = f.cross_attn();
    const auto ln = [](const torch::Tensor& t, torch::nn::LayerNorm& n) {
        const torch::Tensor mu = t.mean(-1, true);
        const torch::Tensor var = (t - mu).pow(2).mean(-1, true);
        return (t - mu) / torch::sqrt(var + 1e-5) * n->weight + n->bias;
    };
    const torch::Tensor xn = ln(x, pa.norm);
    const torch::Tensor cn = ln(ctx, pa.norm_context);
    const int64_t d = pa.fn->options.dim_head();
    const torch::Tensor q = torch::matmul(xn, pa.fn->to_q->weight.t());
    const torch::Tensor kv = torch::matmul(cn, pa.fn->to_kv->weight.t());
    const torch::Tensor k = kv.slice(-1, 0, d);
    const torch::Tensor v = kv.slice(-1, d, 2 * d);
    const torch::Tensor a = torch::softmax(torch::matmul(q, k.transpose(1, 2)) / std::sqrt(d), -1);
    x = x + torch::matmul(torch::matmul(a, v), pa.fn->to_out->weight.t()) + pa.fn->to_out->bias;
    PreNormFeedForwardImpl& pf = f.cross_ff();
    auto* l1 = pf.fn->net[0]->as<torch::nn::Linear>();
    auto* l2 = pf.fn->net[2]->as<torch::nn::Linear>();
    const torch::Tensor h = torch::matmul(ln(x, pf.norm), l1->weight.t()) + l1->bias;
    const int64_t half = h.size(-1) / 2;
    const torch::Tensor g = h.slice(-1, half, 2 * half);
    const torch::Tensor gelu = 0.5 * g * (1 + torch::erf(g / std::sqrt(2.0)));
    return x + torch::matmul(h.slice(-1, 0, half) * gelu, l2->weight.t()) + l2->bias;
}

TEST(GMFFusionLayer, MatchesTheSpecFormulaWithAndWithoutLcpe) {
    for (const bool lcpe : {false, true}) {
        FusionLayer f(FusionLayerOptions(16, 16).dim_head(8).lcpe(lcpe));
        gmf_randomize(*f, 3);
        const torch::Tensor ctx = torch::randn({2, 7, 16});
        const torch::Tensor x = torch::randn({2, 11, 16});
        torch::NoGradGuard no_grad;
        const torch::Tensor out = f->forward(x, ctx);
        EXPECT_EQ(out.sizes(), x.sizes());
        EXPECT_LT(gmf_max_abs(out, gmf_fusion_formula(*f, ctx, x)), 1e-5) << "lcpe " << lcpe;
    }
}

TEST(GMFFusionLayer, ParameterNamesAndShapesAreTheReferences) {
    FusionLayer f(FusionLayerOptions(128, 128).dim_head(64).lcpe(true));
    std::vector<std::pair<std::string, std::vector<int64_t>>> actual;
    for (const auto& [key, t] : state_dict(*f)) actual.emplace_back(key, t.sizes().vec());
    const std::vector<std::pair<std::string, std::vector<int64_t>>> expected = {
        {"cpe.proj_q.weight", {128, 1, 3}},
        {"cpe.proj_q.bias", {128}},
        {"cpe.proj_content.weight", {128, 1, 3}},
        {"cpe.proj_content.bias", {128}},
        {"cross_attend_blocks.0.fn.to_q.weight", {64, 128}},
        {"cross_attend_blocks.0.fn.to_kv.weight", {128, 128}},
        {"cross_attend_blocks.0.fn.to_out.weight", {128, 64}},
        {"cross_attend_blocks.0.fn.to_out.bias", {128}},
        {"cross_attend_blocks.0.norm.weight", {128}},
        {"cross_attend_blocks.0.norm.bias", {128}},
        {"cross_attend_blocks.0.norm_context.weight", {128}},
        {"cross_attend_blocks.0.norm_context.bias", {128}},
        {"cross_attend_blocks.1.fn.net.0.weight", {1024, 128}},
        {"cross_attend_blocks.1.fn.net.0.bias", {1024}},
        {"cross_attend_blocks.1.fn.net.2.weight", {128, 512}},
        {"cross_attend_blocks.1.fn.net.2.bias", {128}},
        {"cross_attend_blocks.1.norm.weight", {128}},
        {"cross_attend_blocks.1.norm.bias", {128}},
    };
    EXPECT_EQ(actual, expected);
}

// A single context token gets all the attention: the attention output is to_out(v) for every query.
TEST(GMFFusionLayer, OneContextTokenGivesEveryQueryItsValue) {
    FusionLayer f(FusionLayerOptions(8, 8).dim_head(4));
    gmf_randomize(*f, 5);
    torch::NoGradGuard no_grad;
    const torch::Tensor ctx = torch::randn({1, 1, 8});
    const torch::Tensor x = torch::randn({1, 5, 8});
    PreNormAttentionImpl& pa = f->cross_attn();
    const torch::Tensor attn = pa.forward(x, ctx);
    const torch::Tensor v = pa.fn->to_kv->forward(pa.norm_context->forward(ctx)).slice(-1, 4, 8);
    const torch::Tensor expected = pa.fn->to_out->forward(v).expand({1, 5, 8});
    EXPECT_LT(gmf_max_abs(attn, expected), 1e-6);
}

TEST(GMFFusionLayer, LcpeIsADepthwiseThreeTapConvolutionAlongTheTokens) {
    LCPE lcpe(FusionLayerOptions(2, 3));
    torch::NoGradGuard no_grad;
    lcpe->proj_q->weight.copy_(torch::tensor({1.0f, 2.0f, 3.0f, 0.0f, 1.0f, 0.0f}).view({2, 1, 3}));
    lcpe->proj_q->bias.copy_(torch::tensor({0.5f, -1.0f}));
    // Channel 0 over tokens [1, 2, 3]; channel 1 over [4, 5, 6]; zero padding at both ends.
    const torch::Tensor t = torch::tensor({1.0f, 4.0f, 2.0f, 5.0f, 3.0f, 6.0f}).view({1, 3, 2});
    const torch::Tensor out = lcpe->encode_query(t);
    // ch0: conv = [0·1+1·2+2·3, 1·1+2·2+3·3, 2·1+3·2+0·3] + 0.5 = [8.5, 14.5, 8.5]; + t.
    // ch1: conv = middle tap only = [4, 5, 6] − 1; + t.
    const torch::Tensor expected =
        torch::tensor({9.5f, 7.0f, 16.5f, 9.0f, 11.5f, 11.0f}).view({1, 3, 2});
    EXPECT_LT(gmf_max_abs(out, expected), 1e-6);
    EXPECT_EQ(lcpe->proj_content->weight.sizes(), (std::vector<int64_t>{3, 1, 3}));
}

TEST(GMFFusionLayer, WrongShapesAreClearErrors) {
    FusionLayer f(FusionLayerOptions(16, 8));
    EXPECT_THAT(gmf_error_of([&] {
                    f->forward(torch::randn({1, 3, 16}), torch::randn({1, 4, 16}));
                }),
                HasSubstr("context has shape [1, 4, 16], expected [B, L, 8]"));
    EXPECT_THAT(gmf_error_of([&] {
                    f->forward(torch::randn({1, 3, 16}), torch::randn({2, 4, 8}));
                }),
                HasSubstr("batch"));
    EXPECT_THAT(gmf_error_of([] { FusionLayer(FusionLayerOptions(16, 8).dim_head(0)); }),
                HasSubstr("FusionLayerOptions.dim_head = 0"));
}

// ---- image encoder ------------------------------------------------------------------------

TEST(GMFImageEncoder, TorchvisionNamesAndTheStrideEightMap) {
    ResNet34Layer2 trunk;
    const TensorDict sd = state_dict(*trunk);
    std::map<std::string, std::vector<int64_t>> shapes;
    int64_t values = 0;
    for (const auto& [key, t] : sd) {
        shapes[key] = t.sizes().vec();
        if (t.is_floating_point()) values += t.numel();
    }
    // conv1, bn1, 3 + 4 BasicBlocks, one downsample: 1 + 5 + 7·(2 + 10) + 6 = 96 entries.
    EXPECT_EQ(sd.size(), 96u);
    EXPECT_EQ(sd.front().first, "conv1.weight");
    EXPECT_EQ(shapes.at("conv1.weight"), (std::vector<int64_t>{64, 3, 7, 7}));
    EXPECT_EQ(shapes.at("layer1.2.conv2.weight"), (std::vector<int64_t>{64, 64, 3, 3}));
    EXPECT_EQ(shapes.at("layer2.0.conv1.weight"), (std::vector<int64_t>{128, 64, 3, 3}));
    EXPECT_EQ(shapes.at("layer2.0.downsample.0.weight"), (std::vector<int64_t>{128, 64, 1, 1}));
    EXPECT_EQ(shapes.at("layer2.3.bn2.running_var"), (std::vector<int64_t>{128}));
    EXPECT_EQ(shapes.count("layer1.0.downsample.0.weight"), 0u);
    EXPECT_EQ(shapes.count("layer3.0.conv1.weight"), 0u);
    // 1,351,104 float32 values in the reference fixture's image encoder (parameters + BN
    // statistics; the 16 int64 counters not counted).
    EXPECT_EQ(values, 1351104);
    trunk->eval();
    torch::NoGradGuard no_grad;
    EXPECT_EQ(trunk->forward(torch::rand({2, 3, 120, 160})).sizes(),
              (std::vector<int64_t>{2, 128, 15, 20}));
    ImageEncoder enc;
    enc->eval();
    EXPECT_EQ(enc->tokens(torch::rand({1, 3, 120, 160})).sizes(),
              (std::vector<int64_t>{1, 300, 128}));
    EXPECT_THAT(gmf_error_of([&] {
                    trunk->forward(torch::rand({1, 4, 32, 32}));
                }),
                HasSubstr("expected [B, 3, H, W]"));
}

// Tokens are the feature map in row-major raster order.
TEST(GMFImageEncoder, TokensAreTheMapInRasterOrder) {
    ImageEncoder enc;
    enc->eval();
    torch::NoGradGuard no_grad;
    const torch::Tensor img = torch::rand({1, 3, 64, 48});
    const torch::Tensor map = enc->forward(img);  // [1, 128, 8, 6]
    const torch::Tensor tok = enc->tokens(img);
    EXPECT_TRUE(torch::equal(tok[0][6 * 3 + 4], map[0].select(1, 3).select(1, 4)));
}

// A torchvision-style file: trunk keys plus layer3/layer4/fc, which are ignored.
TensorDict gmf_torchvision_weights(ResNet34Layer2Impl& source) {
    TensorDict w = state_dict(source);
    w.emplace_back("layer3.0.conv1.weight", torch::randn({256, 128, 3, 3}));
    w.emplace_back("layer4.2.bn2.running_var", torch::rand({512}));
    w.emplace_back("fc.weight", torch::randn({1000, 512}));
    w.emplace_back("fc.bias", torch::randn({1000}));
    return w;
}

TEST(GMFImageEncoder, LoadsAPlainDictIgnoringTheLayersBeyondLayer2) {
    ResNet34Layer2 source;
    gmf_randomize(*source, 11);
    const auto dir = test::scratch_dir();
    write_tensor_dict(dir / "resnet34_plain.pt", gmf_torchvision_weights(*source));
    ResNet34Layer2 target;
    load_resnet_weights(*target, dir / "resnet34_plain.pt");
    source->eval();
    target->eval();
    torch::NoGradGuard no_grad;
    const torch::Tensor img = torch::rand({1, 3, 40, 56});
    EXPECT_TRUE(torch::equal(source->forward(img), target->forward(img)));
}

// torchvision's own resnet34-333f7ec4.pth has no num_batches_tracked; every other key is needed.
TEST(GMFImageEncoder, MissingKeysAreErrorsExceptTheBatchCounters) {
    ResNet34Layer2 source;
    gmf_randomize(*source, 12);
    TensorDict w;
    for (auto& item : gmf_torchvision_weights(*source)) {
        if (item.first.find("num_batches_tracked") == std::string::npos) w.push_back(item);
    }
    ResNet34Layer2 target;
    EXPECT_NO_THROW(load_resnet_weights(*target, w, "old.pth"));
    EXPECT_TRUE(torch::equal(target->layer2->ptr<ResNetBasicBlockImpl>(3)->bn2->running_mean,
                             source->layer2->ptr<ResNetBasicBlockImpl>(3)->bn2->running_mean));
    TensorDict missing;
    for (auto& item : w) {
        if (item.first != "layer2.1.bn1.weight") missing.push_back(item);
    }
    EXPECT_THAT(gmf_error_of([&] { load_resnet_weights(*target, missing, "cut.pt"); }),
                HasSubstr("missing key 'layer2.1.bn1.weight'"));
    TensorDict prefixed = w;
    prefixed.emplace_back("module.conv1.weight", torch::randn({64, 3, 7, 7}));
    EXPECT_THAT(gmf_error_of([&] { load_resnet_weights(*target, prefixed, "dp.pt"); }),
                HasSubstr("dp.pt: key 'module.conv1.weight' is not a torchvision resnet34 key"));
}

// torch.jit.save(torch.jit.script(resnet34())) written here through LibTorch's own TorchScript
// writer: submodules named as torchvision's, parameters and buffers as attributes.
void gmf_write_torchscript(const std::filesystem::path& path, const TensorDict& weights) {
    torch::jit::Module root{c10::QualifiedName("__torch__.torchvision.models.resnet.ResNet")};
    std::map<std::string, torch::jit::Module> modules{{"", root}};
    for (const auto& [key, tensor] : weights) {
        std::string parent;
        size_t start = 0;
        for (size_t dot = key.find('.'); dot != std::string::npos; dot = key.find('.', start)) {
            const std::string name = key.substr(start, dot - start);
            const std::string path_so_far = parent.empty() ? name : parent + "." + name;
            if (!modules.count(path_so_far)) {
                std::string cls = "__torch__.m_" + path_so_far;
                std::replace(cls.begin() + 10, cls.end(), '.', '_');
                torch::jit::Module child{c10::QualifiedName(cls)};
                modules.at(parent).register_module(name, child);
                modules.emplace(path_so_far, child);
            }
            parent = path_so_far;
            start = dot + 1;
        }
        const std::string leaf = key.substr(start);
        const bool buffer = leaf.rfind("running_", 0) == 0 || leaf == "num_batches_tracked";
        modules.at(parent).register_parameter(leaf, tensor, buffer);
    }
    root.save(path.string());
}

TEST(GMFImageEncoder, LoadsATorchScriptFile) {
    ResNet34Layer2 source;
    gmf_randomize(*source, 13);
    const auto dir = test::scratch_dir();
    gmf_write_torchscript(dir / "resnet34_script.pt", gmf_torchvision_weights(*source));
    const TensorDict read = read_resnet_weights(dir / "resnet34_script.pt");
    EXPECT_EQ(read.size(), state_dict(*source).size() + 4);
    ResNet34Layer2 target;
    load_resnet_weights(*target, dir / "resnet34_script.pt");
    source->eval();
    target->eval();
    torch::NoGradGuard no_grad;
    const torch::Tensor img = torch::rand({1, 3, 32, 32});
    EXPECT_TRUE(torch::equal(source->forward(img), target->forward(img)));
}

// torchvision's download is torch.save(OrderedDict): the error says so and prints the export.
TEST(GMFImageEncoder, AnOrderedDictFileSaysSoAndPrintsTheExport) {
    const auto dir = test::scratch_dir();
    const auto path = dir / "resnet34-b627a593.pth";
    test::write_torch_save(path,
                           test::TorchSavePickle()
                               .ordered_dict()
                               .str("conv1.weight")
                               .tensor("0", 3)
                               .end_items()
                               .done(),
                           {{"0", {1.0f, 2.0f, 3.0f}}});
    ResNet34Layer2 trunk;
    const std::string message = gmf_error_of([&] { load_resnet_weights(*trunk, path); });
    EXPECT_THAT(message, HasSubstr("holds an OrderedDict"));
    EXPECT_THAT(message, HasSubstr("LibTorch 1.13 cannot unpickle"));
    EXPECT_THAT(message,
                HasSubstr("/usr/bin/python3 -c \"import torch; torch.save(dict(torch.load('" +
                          path.string() + "', map_location='cpu')), '" +
                          (dir / "resnet34-b627a593_plain.pt").string() + "')\""));
    EXPECT_THAT(gmf_error_of([&] { load_resnet_weights(*trunk, dir / "absent.pth"); }),
                HasSubstr("absent.pth: no such file"));
}

TEST(GMFImageEncoder, FrozenEncoderHasNoGradientAndStaysInEvalMode) {
    ImageEncoder frozen(ImageEncoderOptions().frozen(true));
    for (const auto& p : frozen->parameters()) EXPECT_FALSE(p.requires_grad());
    frozen->train();
    EXPECT_FALSE(frozen->backbone->is_training());
    EXPECT_FALSE(frozen->backbone->bn1->is_training());
    ImageEncoder trained;
    trained->train();
    EXPECT_TRUE(trained->backbone->bn1->is_training());
    for (const auto& p : trained->parameters()) EXPECT_TRUE(p.requires_grad());

    // Inside GMF-PointDSC: the point network trains, the frozen encoder does not.
    PointDSC model(PointDSCOptions().gmf(GMFOptions().enabled(true).freeze_image_encoder(true)));
    model->train();
    EXPECT_FALSE(model->encoder->image_encoder->backbone->bn1->is_training());
    EXPECT_TRUE(model->encoder->pointcn[0]->is_training());
    EXPECT_FALSE(model->encoder->image_encoder->backbone->conv1->weight.requires_grad());
}

// ---- preprocessing ------------------------------------------------------------------------

TEST(GMFImagePreprocessing, EightBitRgbBecomesChwInZeroOne) {
    ColorImage img;
    img.width = 2;
    img.height = 1;
    img.data = {0, 51, 255, 10, 20, 30};
    ImagePreprocessing keep;
    keep.width = 2;
    keep.height = 1;
    const torch::Tensor t = image_tensor(img, keep);
    EXPECT_EQ(t.sizes(), (std::vector<int64_t>{3, 1, 2}));
    EXPECT_FLOAT_EQ(t[0][0][0].item<float>(), 0.0f);
    EXPECT_FLOAT_EQ(t[1][0][0].item<float>(), 0.2f);
    EXPECT_FLOAT_EQ(t[2][0][0].item<float>(), 1.0f);
    EXPECT_FLOAT_EQ(t[2][0][1].item<float>(), 30.0f / 255.0f);
    keep.imagenet_normalize = true;
    const torch::Tensor n = image_tensor(img, keep);
    EXPECT_NEAR(n[2][0][0].item<float>(), (1.0f - 0.406f) / 0.225f, 1e-6);
    img.data.pop_back();
    EXPECT_THAT(gmf_error_of([&] { image_tensor(img, keep); }),
                HasSubstr("expected width·height·3"));
}

// cv2.resize(INTER_LINEAR): a 4× reduction (640×480 → 160×120) averages source pixels 4i+1 and
// 4i+2 in each axis; an enlargement clamps at the edges.
TEST(GMFImagePreprocessing, ResizeIsCv2InterLinear) {
    const torch::Tensor src = torch::rand({1, 3, 8, 16});
    ImagePreprocessing quarter;
    quarter.width = 4;
    quarter.height = 2;
    const torch::Tensor out = preprocess_images(src, quarter);
    ASSERT_EQ(out.sizes(), (std::vector<int64_t>{1, 3, 2, 4}));
    for (int64_t y = 0; y < 2; ++y) {
        for (int64_t x = 0; x < 4; ++x) {
            const torch::Tensor block = src.index({0, torch::indexing::Slice(),
                                                   torch::indexing::Slice(4 * y + 1, 4 * y + 3),
                                                   torch::indexing::Slice(4 * x + 1, 4 * x + 3)});
            EXPECT_LT(gmf_max_abs(out[0].select(1, y).select(1, x), block.mean({1, 2})), 1e-6);
        }
    }
    const torch::Tensor row = torch::tensor({1.0f, 3.0f}).view({1, 1, 1, 2}).expand({1, 3, 1, 2});
    ImagePreprocessing twice;
    twice.width = 4;
    twice.height = 1;
    const torch::Tensor up = preprocess_images(row, twice)[0][0][0];
    // source x = (d + ½)/2 − ½ = −¼, ¼, ¾, 1¼ → clamped 0, then 1.5, 2.5, clamped 3.
    EXPECT_LT(gmf_max_abs(up, torch::tensor({1.0f, 1.5f, 2.5f, 3.0f})), 1e-6);
    // The default is the reference's 160×120.
    EXPECT_EQ(preprocess_images(torch::rand({2, 3, 480, 640})).sizes(),
              (std::vector<int64_t>{2, 3, 120, 160}));
}

// ---- the NonLocal / PointDSC hook ---------------------------------------------------------

BackboneInput gmf_random_input(int64_t n, uint64_t seed) {
    torch::manual_seed(seed);
    const torch::Tensor src = torch::rand({1, n, 3});
    const torch::Tensor tgt = src + 0.01 * torch::randn({1, n, 3});
    BackboneInput in = BackboneInput::from_points(src, tgt);
    in.src_image = torch::rand({1, 3, 48, 64});
    in.tgt_image = torch::rand({1, 3, 48, 64});
    return in;
}

// GMF off builds none of GMF's modules: the plain key set (358) and the plain NonLocal output
// feat + message (parity_pointdsc checks the numbers against the reference).
TEST(GMFPointDSCHook, GMFOffIsThePlainBackbone) {
    torch::manual_seed(21);
    PointDSC plain{PointDSCOptions().evaluation(PointDSCEvaluation::kDense)};
    EXPECT_EQ(state_dict(*plain).size(), 358u);
    EXPECT_FALSE(plain->encoder->image_encoder);
    EXPECT_FALSE(plain->encoder->nonlocal[0]->fusion_layer_2);
    plain->eval();
    const BackboneInput in = gmf_random_input(64, 22);
    torch::NoGradGuard no_grad;
    const torch::Tensor compat = plain->compatibility(in);
    NonLocalBlockImpl& b = *plain->encoder->nonlocal[0];
    const torch::Tensor feat = torch::randn({1, 128, 64});
    EXPECT_TRUE(torch::equal(b.forward(feat, compat),
                             feat + b.fc_message->forward(b.attention_message(feat, compat))));
    EXPECT_THAT(gmf_error_of([&] {
                    b.forward(feat, compat, torch::randn({1, 300, 128}));
                }),
                HasSubstr("GMF is off"));
}

TEST(GMFPointDSCHook, GMFOnOwnsTheFusionLayersAndNeedsBothImages) {
    PointDSC model{PointDSCOptions().gmf(GMFOptions().enabled(true))};
    const TensorDict sd = state_dict(*model);
    EXPECT_EQ(sd.size(), 684u);
    int64_t fusion_values = 0;
    for (const auto& [key, t] : sd) {
        if (key.find("fusion_layer_") != std::string::npos) fusion_values += t.numel();
    }
    EXPECT_EQ(fusion_values, 3020800);  // README: 13 fusion layers
    model->eval();
    BackboneInput in = gmf_random_input(64, 23);
    in.tgt_image = torch::Tensor();
    torch::NoGradGuard no_grad;
    EXPECT_THAT(gmf_error_of([&] { model->forward(in); }),
                HasSubstr("PointDSC (GMF): BackboneInput.tgt_image is undefined"));
    in.tgt_image = torch::rand({2, 3, 48, 64});
    EXPECT_THAT(gmf_error_of([&] { model->forward(in); }),
                HasSubstr("tgt_image has shape [2, 3, 48, 64], expected [1, 3, H, W]"));
    in.tgt_image = torch::rand({1, 3, 48, 64}).to(torch::kFloat64);
    EXPECT_THAT(gmf_error_of([&] { model->forward(in); }), HasSubstr("expected float32"));
}

// Fusion-2 does not depend on β: the dense and the tiled forms agree with GMF on, and the block
// output is message + Fusion2(F_i, feat).
TEST(GMFPointDSCHook, DenseAndTiledFormsAgreeWithGMF) {
    torch::manual_seed(31);
    PointDSC dense{
        PointDSCOptions().gmf(GMFOptions().enabled(true)).evaluation(PointDSCEvaluation::kDense)};
    CompatibilityTiling tiling;
    tiling.tile_rows = 40;
    tiling.key_block = 50;
    PointDSC tiled{PointDSCOptions()
                       .gmf(GMFOptions().enabled(true))
                       .evaluation(PointDSCEvaluation::kTiled)
                       .tiling(tiling)};
    load_state_dict(*tiled, state_dict(*dense), "dense");
    dense->eval();
    tiled->eval();
    const BackboneInput in = gmf_random_input(150, 32);
    torch::NoGradGuard no_grad;
    const BackboneOutput a = dense->forward(in);
    const BackboneOutput b = tiled->forward(in);
    const double scale = a.features.abs().max().item<double>();
    EXPECT_LT(gmf_max_abs(a.features, b.features) / scale, 1e-5);

    NonLocalBlockImpl& block = *dense->encoder->nonlocal[0];
    const torch::Tensor F_i = dense->encoder->image_context(in.src_image, in.tgt_image);
    EXPECT_EQ(F_i.sizes(), (std::vector<int64_t>{1, 48, 128}));  // (48/8)·(64/8) tokens
    const torch::Tensor compat = dense->compatibility(in);
    const torch::Tensor feat = torch::randn({1, 128, 150});
    const torch::Tensor expected =
        block.fc_message->forward(block.attention_message(feat, compat)) +
        block.fuse_image(feat, F_i);
    EXPECT_TRUE(torch::equal(block.forward(feat, compat, F_i), expected));
}

// Training through GMF: gradients reach the image encoder, Fusion-1 and every Fusion-2.
TEST(GMFPointDSCHook, GradientsReachEveryFusionLayerAndTheEncoder) {
    torch::manual_seed(41);
    PointDSC model{PointDSCOptions().gmf(GMFOptions().enabled(true))};
    model->train();
    BackboneInput in = gmf_random_input(64, 42);
    const BackboneOutput out = model->forward(in);
    (out.logits.sum() + out.similarity.sum()).backward();
    EXPECT_TRUE(model->encoder->image_encoder->backbone->conv1->weight.grad().defined());
    EXPECT_TRUE(model->encoder->fusion_layer_1->cross_attn().fn->to_q->weight.grad().defined());
    for (size_t i = 0; i < model->encoder->nonlocal.size(); ++i) {
        const auto& g = model->encoder->nonlocal[i]->fusion_layer_2->cpe->proj_q->weight.grad();
        ASSERT_TRUE(g.defined()) << "block " << i;
        EXPECT_GT(g.abs().sum().item<double>(), 0.0) << "block " << i;
    }
}

}  // namespace
}  // namespace gmf::models
