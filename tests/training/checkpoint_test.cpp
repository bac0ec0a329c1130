// SPDX-License-Identifier: MIT
#include "gmf/training/checkpoint.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <caffe2/serialize/inline_container.h>

#include "gmf/core/error.hpp"
#include "gmf/models/backbones/pointcn.hpp"
#include "gmf/models/backbones/pointdsc.hpp"
#include "models/small_backbone_config.hpp"
#include "test_data.hpp"

namespace gmf::training {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

models::BackboneConfig checkpoint_test_config() {
    models::BackboneConfig c = test::small_backbone_config(2, 8);
    c.inlier_threshold = 0.2;
    return c;
}

// One Adam step on a fixed batch, so the optimizer has state worth restoring.
void checkpoint_test_step(models::Backbone& b, torch::optim::Optimizer& opt) {
    torch::manual_seed(11);
    const auto in = models::BackboneInput::from_points(torch::rand({1, 20, 3}),
                                                       torch::rand({1, 20, 3}));
    opt.zero_grad();
    b.forward(in).logits.pow(2).mean().backward();
    opt.step();
}

TEST(Checkpoint, RoundTripOfWeightsMetaAndOptimizer) {
    const fs::path dir = test::scratch_dir();
    torch::manual_seed(1);
    auto a = models::make_backbone("pointcn", checkpoint_test_config());
    torch::optim::Adam opt_a(a->module().parameters(), torch::optim::AdamOptions(1e-2));
    checkpoint_test_step(*a, opt_a);
    const nlohmann::json meta = {{"model", "pointcn"}, {"epoch", 3}};
    write_checkpoint(dir / "ck.pt", a->module(), &opt_a, meta);

    const Checkpoint ck = read_checkpoint(dir / "ck.pt");
    nlohmann::json expected = meta;
    expected[kWeightsHashKey] = weights_sha256(models::state_dict(a->module()));
    EXPECT_EQ(ck.meta, expected);
    EXPECT_FALSE(ck.optimizer.empty());
    EXPECT_EQ(ck.weights.size(), models::state_dict(a->module()).size());  // "_gmf." keys apart

    torch::manual_seed(2);  // other initial weights
    auto b = models::make_backbone("pointcn", checkpoint_test_config());
    models::load_state_dict(b->module(), ck.weights, "ck");
    torch::optim::Adam opt_b(b->module().parameters(), torch::optim::AdamOptions(1e-2));
    load_optimizer_state(opt_b, ck.optimizer, "ck");
    // The next step is the same on both: the moments came back too.
    checkpoint_test_step(*a, opt_a);
    checkpoint_test_step(*b, opt_b);
    const auto pa = a->module().parameters(), pb = b->module().parameters();
    for (size_t i = 0; i < pa.size(); ++i) EXPECT_TRUE(torch::equal(pa[i], pb[i])) << i;
}

// Issue 21 item 5: a flipped bit inside a tensor used to load silently and change the result.
TEST(Checkpoint, AnAlteredTensorFailsTheWeightsHash) {
    const fs::path dir = test::scratch_dir();
    auto a = models::make_backbone("pointcn", checkpoint_test_config());
    write_checkpoint(dir / "ck.pt", a->module(), nullptr, {{"model", "pointcn"}});
    EXPECT_EQ(read_checkpoint(dir / "ck.pt").meta.at(kWeightsHashKey).get<std::string>().size(),
              64u);
    // Copy the archive with the lowest bit of one float flipped: still finite, still loadable.
    caffe2::serialize::PyTorchStreamReader reader((dir / "ck.pt").string());
    {
        caffe2::serialize::PyTorchStreamWriter writer((dir / "flipped.pt").string());
        bool flipped = false;
        for (const std::string& name : reader.getAllRecords()) {
            if (name == ".data/version") continue;  // the writer adds its own
            auto [data, size] = reader.getRecord(name);
            if (!flipped && name.rfind("data/", 0) == 0 && size >= 4) {
                static_cast<unsigned char*>(data.get())[0] ^= 1;
                flipped = true;
            }
            writer.writeRecord(name, data.get(), size);
        }
        writer.writeEndOfFile();
        ASSERT_TRUE(flipped);
    }
    EXPECT_NO_THROW(models::read_tensor_dict(dir / "flipped.pt"));  // the bytes themselves read
    try {
        read_checkpoint(dir / "flipped.pt");
        FAIL() << "expected a FormatError";
    } catch (const FormatError& e) {
        EXPECT_THAT(e.what(), HasSubstr((dir / "flipped.pt").string() + ": the weights' SHA-256"));
        EXPECT_THAT(e.what(), HasSubstr("altered or corrupted"));
    }
    EXPECT_THROW(load_backbone("pointcn", dir / "flipped.pt", checkpoint_test_config()),
                 FormatError);
}

TEST(Checkpoint, WritesAreAtomic) {
    const fs::path dir = test::scratch_dir();
    auto m = models::make_backbone("pointcn", checkpoint_test_config());
    write_checkpoint(dir / "last.pt", m->module(), nullptr, {{"epoch", 1}});
    write_checkpoint(dir / "last.pt", m->module(), nullptr, {{"epoch", 2}});  // replaces
    EXPECT_EQ(read_checkpoint(dir / "last.pt").meta["epoch"], 2);
    // A write that cannot be renamed into place (a folder is there) fails, names the path and
    // leaves neither a temp file nor a change behind.
    fs::create_directories(dir / "taken.pt" / "x");
    try {
        write_checkpoint(dir / "taken.pt", m->module(), nullptr, {{"epoch", 3}});
        FAIL() << "no error";
    } catch (const IoError& e) {
        EXPECT_THAT(e.what(), HasSubstr("taken.pt"));
    }
    EXPECT_TRUE(fs::is_directory(dir / "taken.pt" / "x"));
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
    EXPECT_THAT(names, ::testing::UnorderedElementsAre("last.pt", "taken.pt"));
}

TEST(Checkpoint, LoadBackboneChecksTheModelAndTheFile) {
    const fs::path dir = test::scratch_dir();
    auto m = models::make_backbone("pointcn", checkpoint_test_config());
    write_checkpoint(dir / "ck.pt", m->module(), nullptr,
                     {{"model", "pointcn"}, {"config", backbone_config_json(checkpoint_test_config())}});
    // The checkpoint's own config (2 layers, 8 channels) wins over the default fallback.
    auto loaded = load_backbone("pointcn", dir / "ck.pt");
    auto* cn = dynamic_cast<models::PointCNImpl*>(loaded.get());
    ASSERT_NE(cn, nullptr);
    EXPECT_EQ(cn->pointcn.size(), 2u);
    EXPECT_EQ(cn->options.solver().inlier_threshold, 0.2);
    EXPECT_FALSE(loaded->module().is_training());
    EXPECT_TRUE(torch::equal(cn->layer0->weight,
                             dynamic_cast<models::PointCNImpl*>(m.get())->layer0->weight));

    // A plain state dict (e.g. converted from Python) loads into the fallback config.
    models::save_state_dict(m->module(), dir / "plain.pt");
    EXPECT_NO_THROW(load_backbone("pointcn", dir / "plain.pt", checkpoint_test_config()));
    EXPECT_THROW(load_backbone("pointcn", dir / "plain.pt"), FormatError);  // 12 layers expected

    try {
        load_backbone("pointdsc", dir / "ck.pt");
        FAIL() << "no error";
    } catch (const InvalidArgument& e) {
        EXPECT_THAT(e.what(), HasSubstr("a checkpoint of 'pointcn', not of 'pointdsc'"));
    }
    try {
        load_backbone("pointcn", dir / "missing.pt");
        FAIL() << "no error";
    } catch (const IoError& e) {
        EXPECT_THAT(e.what(), HasSubstr("missing.pt"));
    }
    try {
        load_backbone("nope", dir / "ck.pt");
        FAIL() << "no error";
    } catch (const InvalidArgument& e) {
        EXPECT_THAT(e.what(), HasSubstr("unknown backbone 'nope'"));
    }
}

// BackboneConfig::gmf builds GMF-PointDSC through make_backbone, survives a checkpoint, defaults to
// off for checkpoints written before it existed, and is refused by backbones without GMF.
TEST(Checkpoint, GraphFeaturesRoundTripAndOldMetaHasNone) {
    const fs::path dir = test::scratch_dir();
    models::BackboneConfig c = checkpoint_test_config();
    c.graph_features = true;
    auto m = models::make_backbone("pointdsc", c);
    write_checkpoint(dir / "graph.pt", m->module(), nullptr,
                     {{"model", "pointdsc"}, {"config", backbone_config_json(c)}});
    models::BackboneConfig loaded_config;
    auto loaded = load_backbone("pointdsc", dir / "graph.pt", {}, &loaded_config);
    EXPECT_TRUE(loaded_config.graph_features);
    auto* dsc = dynamic_cast<models::PointDSCImpl*>(loaded.get());
    ASSERT_NE(dsc, nullptr);
    EXPECT_TRUE(dsc->options.graph_features());
    EXPECT_EQ(dsc->encoder->layer0->weight.size(1), 6 + models::kGraphFeatureChannels);
    // Written only when on: the meta of a model without them is as before.
    EXPECT_FALSE(backbone_config_json(checkpoint_test_config()).contains("graph_features"));
    EXPECT_FALSE(backbone_config_from_json(backbone_config_json(checkpoint_test_config()), "old.pt")
                     .graph_features);
}

TEST(Checkpoint, TheGMFSwitchBuildsGMFPointDSCAndRoundTrips) {
    const fs::path dir = test::scratch_dir();
    models::BackboneConfig c = checkpoint_test_config();
    c.gmf = true;
    auto m = models::make_backbone("pointdsc", c);
    const auto params = m->module().named_parameters();
    bool has_encoder = false, has_fusion1 = false;
    for (const auto& p : params) {
        has_encoder = has_encoder || p.key().find("image_encoder.") != std::string::npos;
        has_fusion1 = has_fusion1 || p.key().find("fusion_layer_1.") != std::string::npos;
    }
    EXPECT_TRUE(has_encoder);
    EXPECT_TRUE(has_fusion1);
    write_checkpoint(dir / "gmf.pt", m->module(), nullptr,
                     {{"model", "pointdsc"}, {"config", backbone_config_json(c)}});
    auto loaded = load_backbone("pointdsc", dir / "gmf.pt");
    auto* dsc = dynamic_cast<models::PointDSCImpl*>(loaded.get());
    ASSERT_NE(dsc, nullptr);
    EXPECT_TRUE(dsc->options.gmf().enabled());
    EXPECT_EQ(loaded->module().named_parameters().size(), params.size());

    nlohmann::json old = backbone_config_json(checkpoint_test_config());
    old.erase("gmf");
    EXPECT_FALSE(backbone_config_from_json(old, "old.pt").gmf);
    EXPECT_TRUE(backbone_config_json(c).at("gmf").get<bool>());
    // The variants are stored by name and read back as the same enums; an unknown name is a
    // format error naming the file and the field.
    models::BackboneConfig variant = checkpoint_test_config();
    variant.texture_concat = models::TextureConcat::kFeatures;
    nlohmann::json named = backbone_config_json(variant);
    EXPECT_EQ(named.at("texture_concat"), "features");
    EXPECT_EQ(backbone_config_from_json(named, "v.pt").texture_concat,
              models::TextureConcat::kFeatures);
    named["texture_concat"] = "colour";
    try {
        backbone_config_from_json(named, "v.pt");
        FAIL() << "no error";
    } catch (const FormatError& e) {
        EXPECT_THAT(e.what(), HasSubstr("v.pt: meta.config.texture_concat = 'colour'"));
    }
    named = backbone_config_json(checkpoint_test_config());
    named["gmf_lcpe_order"] = "hilbert";
    EXPECT_THROW(backbone_config_from_json(named, "v.pt"), FormatError);

    // Every built-in backbone builds its GMF form from the switch and keeps it through a
    // checkpoint.
    for (const char* name : {"pointcn", "3dregnet", "dgr"}) {
        auto g = models::make_backbone(name, c);
        std::size_t encoder = 0;
        for (const auto& p : g->module().named_parameters()) {
            encoder += p.key().find("image_encoder.") != std::string::npos ||
                       p.key().find("img_encoder.") != std::string::npos;  // DGR: the reference name
        }
        EXPECT_GT(encoder, 0u) << name;
        const fs::path file = dir / (std::string(name) + "_gmf.pt");
        write_checkpoint(file, g->module(), nullptr,
                         {{"model", name}, {"config", backbone_config_json(c)}});
        EXPECT_EQ(load_backbone(name, file)->module().named_parameters().size(),
                  g->module().named_parameters().size())
            << name;
    }
    // An extension knows nothing of GMF: asking it for GMF is an error, not its plain form.
    models::register_backbone("checkpoint-test-extension", [](const models::BackboneConfig& cfg) {
        models::BackboneConfig plain = test::small_backbone_config(cfg.num_layers, cfg.num_channels);
        plain.in_dim = cfg.in_dim;
        return models::make_backbone("pointcn", plain);
    });
    try {
        models::make_backbone("checkpoint-test-extension", c);
        FAIL() << "no error";
    } catch (const InvalidArgument& e) {
        EXPECT_THAT(e.what(), HasSubstr("has no GMF integration"));
    }
}

}  // namespace
}  // namespace gmf::training
