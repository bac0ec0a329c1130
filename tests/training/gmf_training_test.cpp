// SPDX-License-Identifier: MIT
// GMF through the training and inference plumbing (issue 4 item 3): views follow their clouds
// through the augmentation's exchange, a GMF model trains and is saved as one, and the learned
// estimator asks the pipeline for views and refuses to run without them.
#include <gmock/gmock.h>
#include <map>
#include <gtest/gtest.h>

#include "gmf/core/error.hpp"
#include "gmf/io/image.hpp"
#include "gmf/pipeline/register_pair.hpp"
#include "gmf/training/batch.hpp"
#include "gmf/training/checkpoint.hpp"
#include "gmf/training/encoder_init.hpp"
#include "gmf/training/image_token_cache.hpp"
#include "gmf/pipeline/learned_estimator.hpp"
#include "gmf/training/trainer.hpp"
#include "models/small_backbone_config.hpp"
#include "test_data.hpp"
#include "training/training_fixtures.hpp"

namespace gmf::training {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

// A w×h image of one colour with a seeded pattern, so that two views differ everywhere.
ColorImage gmf_training_image(int w, int h, std::uint8_t r, std::uint8_t g, std::uint8_t b,
                              std::uint64_t seed) {
    Rng rng(seed);
    ColorImage im;
    im.width = w;
    im.height = h;
    im.data.resize(static_cast<size_t>(w) * h * 3);
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            const int n = static_cast<int>(rng.uniform(-20, 20));
            std::uint8_t* p = im.at(x, y);
            p[0] = static_cast<std::uint8_t>(std::clamp(r + n, 0, 255));
            p[1] = static_cast<std::uint8_t>(std::clamp(g + n, 0, 255));
            p[2] = static_cast<std::uint8_t>(std::clamp(b + n, 0, 255));
        }
    }
    return im;
}

// Pairs whose source view is reddish and target view bluish, written under `dir`.
std::vector<PairSample> gmf_training_pairs(const fs::path& dir, int count, int n,
                                           std::uint64_t seed) {
    auto pairs = fixtures::synthetic_pairs(count, n, 0.4, seed);
    fs::create_directories(dir);
    for (size_t k = 0; k < pairs.size(); ++k) {
        pairs[k].src_image = dir / ("src_" + std::to_string(seed) + "_" + std::to_string(k) + ".png");
        pairs[k].tgt_image = dir / ("tgt_" + std::to_string(seed) + "_" + std::to_string(k) + ".png");
        io::write_png(pairs[k].src_image, gmf_training_image(80, 60, 220, 40, 40, seed + 2 * k));
        io::write_png(pairs[k].tgt_image, gmf_training_image(80, 60, 40, 40, 220, seed + 2 * k + 1));
    }
    return pairs;
}

TEST(GMFTraining, ViewsFollowTheirCloudsThroughTheSwap) {
    const auto pairs = gmf_training_pairs(test::scratch_dir(), 8, 40, 5);
    const auto ptrs = fixtures::pointers_to(pairs);
    Rng rng(9);
    TrainingBatch batch = make_batch(ptrs, 32, AugmentOptions(), 0.10, rng);
    ImageCache images;
    attach_images(&batch, ptrs, images);
    EXPECT_EQ(batch.input.src_image.sizes(), (std::vector<int64_t>{8, 3, 120, 160}));
    EXPECT_EQ(images.size(), 16u);
    int swapped = 0;
    for (int64_t k = 0; k < 8; ++k) {
        // Red minus blue: > 0 for a source view, < 0 for a target view.
        const double src_rb = (batch.input.src_image[k][0] - batch.input.src_image[k][2])
                                  .mean()
                                  .item<double>();
        const double tgt_rb = (batch.input.tgt_image[k][0] - batch.input.tgt_image[k][2])
                                  .mean()
                                  .item<double>();
        const bool s = batch.swapped[static_cast<size_t>(k)];
        swapped += s;
        EXPECT_NEAR(std::abs(src_rb), 180.0 / 255.0, 0.02);
        EXPECT_EQ(src_rb < 0, s) << k;  // exchanged clouds carry exchanged views
        EXPECT_EQ(tgt_rb > 0, s) << k;
    }
    EXPECT_GT(swapped, 0);  // the seed exchanges some pairs and not others
    EXPECT_LT(swapped, 8);

    PairSample bare = pairs[0];
    bare.tgt_image.clear();
    const std::vector<const PairSample*> one = {&bare};
    TrainingBatch b1 = make_batch(one, 32, AugmentOptions(), 0.10, rng);
    try {
        attach_images(&b1, one, images);
        FAIL() << "no error";
    } catch (const IoError& e) {
        EXPECT_THAT(e.what(), HasSubstr("no reference image for fragment 0"));
    }
}

TEST(GMFTraining, ImageAugmentationPerturbsOneViewOfEachPair) {
    const auto pairs = gmf_training_pairs(test::scratch_dir(), 8, 40, 6);
    const auto ptrs = fixtures::pointers_to(pairs);
    Rng rng(3);
    TrainingBatch batch = make_batch(ptrs, 32, AugmentOptions(), 0.10, rng);
    ImageCache images;
    attach_images(&batch, ptrs, images, data::ImagePerturbation::parse("even:0.5-0.5"), &rng);
    int targets = 0;
    for (size_t k = 0; k < ptrs.size(); ++k) {
        const bool s = batch.swapped[k];
        const auto& src = images.get(s ? ptrs[k]->tgt_image : ptrs[k]->src_image);
        const auto& tgt = images.get(s ? ptrs[k]->src_image : ptrs[k]->tgt_image);
        const double rs = (batch.input.src_image[static_cast<int64_t>(k)].mean() / src.mean())
                              .item<double>();
        const double rt = (batch.input.tgt_image[static_cast<int64_t>(k)].mean() / tgt.mean())
                              .item<double>();
        // Exactly one of the two is the half-bright copy (8-bit rounding: within 1%).
        const bool src_dark = std::abs(rs - 0.5) < 0.01, tgt_dark = std::abs(rt - 0.5) < 0.01;
        EXPECT_NE(src_dark, tgt_dark) << k << ": " << rs << ", " << rt;
        EXPECT_TRUE(src_dark ? std::abs(rt - 1) < 1e-6 : std::abs(rs - 1) < 1e-6) << k;
        targets += tgt_dark;
    }
    EXPECT_GT(targets, 0);
    EXPECT_LT(targets, 8);
    // No augmentation draws nothing: the batches of a run without it do not change.
    Rng a(11), b(11);
    TrainingBatch b1 = make_batch(ptrs, 32, AugmentOptions(), 0.10, a);
    attach_images(&b1, ptrs, images, {}, &a);
    EXPECT_EQ(a.uniform(), (make_batch(ptrs, 32, AugmentOptions(), 0.10, b), b.uniform()));
    // It is for GMF only.
    TrainOptions o = fixtures::tiny_options("pointdsc", test::scratch_dir() / "run");
    o.image_augment = data::ImagePerturbation::parse("salt");
    EXPECT_THROW(o.validate(), InvalidArgument);
    o.backbone.gmf = true;
    EXPECT_NO_THROW(o.validate());
}

TEST(GMFTraining, AGMFModelTrainsAndItsEstimatorNeedsTheViews) {
    const fs::path dir = test::scratch_dir();
    const auto train = gmf_training_pairs(dir / "img", 4, 64, 31);
    const auto val = gmf_training_pairs(dir / "img", 2, 64, 32);
    TrainOptions o = fixtures::tiny_options("pointdsc", dir / "run");
    o.backbone.gmf = true;
    o.augment.enabled = false;
    o.learning_rate = 3e-3;
    o.epochs = 2;
    o.steps_per_epoch = 4;
    const TrainResult r = train_on(o, train, val);
    ASSERT_EQ(r.epochs.size(), 2u);
    EXPECT_EQ(r.epochs.back().skipped_steps, 0u);
    EXPECT_LT(r.epochs.back().loss, r.epochs.front().loss);
    EXPECT_TRUE(r.epochs.back().validated);
    const Checkpoint ck = read_checkpoint(r.last);
    EXPECT_TRUE(ck.meta["config"]["gmf"].get<bool>());
    EXPECT_TRUE(ck.meta["options"]["gmf"].get<bool>());
    // The image encoder is saved with the model.
    bool has_encoder = false;
    for (const auto& [key, value] : ck.weights) {
        has_encoder |= key.find("image_encoder.backbone.conv1.weight") != std::string::npos;
    }
    EXPECT_TRUE(has_encoder);

    const estimators::CorrespondenceEstimator estimate =
        fixtures::checkpoint_estimator("pointdsc", r.last);
    EXPECT_TRUE(estimate.needs_images);
    PairViews views = fixtures::pair_views(val[0]);
    const auto res = estimate(val[0].correspondences, views);
    EXPECT_EQ(res.inlier_mask.size(), val[0].correspondences.size());
    // Views change the answer's inputs: swapping them gives other logits, hence (almost surely)
    // another inlier count or transform; at least it must run.
    PairViews swapped;
    swapped.src_image = views.tgt_image;
    swapped.tgt_image = views.src_image;
    EXPECT_EQ(estimate(val[0].correspondences, swapped).inlier_mask.size(),
              val[0].correspondences.size());
    try {
        estimate(val[0].correspondences, PairViews());
        FAIL() << "no error";
    } catch (const InvalidArgument& e) {
        EXPECT_THAT(e.what(), HasSubstr("view is missing"));
    }
    // The pipeline checks before calling it, naming the flags.
    pipeline::RegisterOptions ro;
    ro.method = "pointdsc";
    ro.estimator = estimate;
    try {
        pipeline::estimate_transform(val[0].correspondences, ro);
        FAIL() << "no error";
    } catch (const InvalidArgument& e) {
        EXPECT_THAT(e.what(), HasSubstr("--src-image/--tgt-image"));
    }
    // Asking for the plain architecture of a GMF checkpoint is refused, naming both.
    pipeline::LearnedEstimatorOptions eo;
    eo.model = "pointdsc";
    eo.weights = r.last;
    eo.threads = 1;
    eo.check_gmf = true;
    eo.backbone.gmf = false;
    try {
        pipeline::make_learned_estimator(eo);
        FAIL() << "no error";
    } catch (const InvalidArgument& e) {
        EXPECT_THAT(e.what(), HasSubstr("trained with GMF"));
        EXPECT_THAT(e.what(), HasSubstr("--gmf off"));
    }
    eo.backbone.gmf = true;
    EXPECT_TRUE(pipeline::make_learned_estimator(eo).needs_images);
}

// --image-encoder-weights + --freeze-image-encoder: the encoder of another run, unchanged by
// training (weights and BatchNorm statistics) while the rest of the model learns.
TEST(GMFTraining, AFrozenEncoderFromAnotherRunStaysAsLoaded) {
    const fs::path dir = test::scratch_dir();
    const auto train = gmf_training_pairs(dir / "img", 4, 64, 41);
    TrainOptions a = fixtures::tiny_options("pointdsc", dir / "a");
    a.backbone.gmf = true;
    a.augment.enabled = false;
    a.epochs = 1;
    a.steps_per_epoch = 2;
    const TrainResult ra = train_on(a, train, {});
    TrainOptions b = fixtures::tiny_options("pointcn", dir / "b");
    b.backbone.gmf = true;
    b.augment.enabled = false;
    b.image_encoder_weights = ra.last;
    b.freeze_image_encoder = true;
    b.epochs = 2;
    b.steps_per_epoch = 3;
    b.val_correspondences = 64;
    const TrainResult rb = train_on(b, train, train);  // validated: best.pt has every weight
    ASSERT_GT(rb.best_epoch, 0);
    const Checkpoint ca = read_checkpoint(ra.last), cb = read_checkpoint(rb.best);
    // last.pt leaves the frozen encoder out (it is the file's), and a resume puts it back.
    for (const auto& [key, t] : read_checkpoint(rb.last).weights) {
        EXPECT_EQ(key.find("image_encoder"), std::string::npos) << key;
    }
    TrainOptions more = b;
    more.resume = true;
    more.epochs = 3;
    const TrainResult rm = train_on(more, train, train);
    EXPECT_EQ(rm.epochs.size(), 3u);
    TrainOptions straight = b;
    straight.out = dir / "b3";
    straight.epochs = 3;
    const TrainResult r3 = train_on(straight, train, train);
    EXPECT_EQ(rm.epochs[2].step_losses, r3.epochs[2].step_losses);  // as if it had not stopped
    std::size_t restored = 0;
    std::map<std::string, torch::Tensor> best_b(cb.weights.begin(), cb.weights.end());
    for (const auto& [key, t] : read_checkpoint(rm.best).weights) {
        if (key.find("image_encoder.backbone.") == std::string::npos) continue;
        EXPECT_TRUE(torch::equal(t, best_b.at(key))) << key;
        ++restored;
    }
    EXPECT_EQ(restored, 96u);
    std::map<std::string, torch::Tensor> encoder_a;
    for (const auto& [key, t] : ca.weights) {
        const auto at = key.find("image_encoder.backbone.");
        if (at != std::string::npos) encoder_a[key.substr(at)] = t;
    }
    std::size_t compared = 0;
    for (const auto& [key, t] : cb.weights) {
        const auto at = key.find("image_encoder.backbone.");
        if (at == std::string::npos) continue;
        ASSERT_TRUE(encoder_a.count(key.substr(at))) << key;
        EXPECT_TRUE(torch::equal(t, encoder_a.at(key.substr(at)))) << key;
        ++compared;
    }
    EXPECT_EQ(compared, encoder_a.size());
    // The stem (6 tensors), 7 BasicBlocks (12 each: 2 convs, 2 BNs × 5) and one downsample (6).
    EXPECT_EQ(compared, 96u);
    EXPECT_TRUE(cb.meta["options"]["freeze_image_encoder"].get<bool>());
    EXPECT_EQ(cb.meta["options"]["image_encoder_weights"].get<std::string>(), ra.last.string());
    EXPECT_FALSE(ca.meta["options"].contains("freeze_image_encoder"));  // logged only when set
    EXPECT_NE(rb.epochs.back().loss, rb.epochs.front().loss);

    TrainOptions off = fixtures::tiny_options("pointcn", dir / "c");
    off.freeze_image_encoder = true;
    try {
        off.validate();
        FAIL() << "no error";
    } catch (const InvalidArgument& e) {
        EXPECT_THAT(e.what(), HasSubstr("no image encoder"));
    }
    off.freeze_image_encoder = false;
    off.backbone.gmf = true;
    off.image_encoder_weights = dir / "absent.pt";
    EXPECT_THROW(off.validate(), IoError);
}

// A frozen encoder's tokens, cached once per view (issue 16 item 1), give the network the same
// F_i, logits and gradients as the images run through the encoder, and a trainable encoder
// refuses them.
TEST(GMFTraining, CachedTokensOfAFrozenEncoderEqualTheImagesPath) {
    const auto pairs = gmf_training_pairs(test::scratch_dir(), 4, 48, 77);
    const auto ptrs = fixtures::pointers_to(pairs);
    torch::manual_seed(3);
    const models::BackboneConfig config = test::small_backbone_config(2, 16, true);
    const auto model = models::make_backbone("pointdsc", config);
    EncoderInitOptions freeze;
    freeze.freeze = true;
    init_image_encoders(model->module(), freeze);
    model->module().train();
    const auto encoders = find_image_encoders(model->module());
    ASSERT_EQ(encoders.size(), 1u);

    for (const bool perturb : {false, true}) {
        const data::ImagePerturbation aug =
            perturb ? data::ImagePerturbation::parse("even:0.5-0.5") : data::ImagePerturbation();
        Rng ra(21), rb(21);
        TrainingBatch with_images = make_batch(ptrs, 32, AugmentOptions(), 0.10, ra);
        TrainingBatch with_tokens = make_batch(ptrs, 32, AugmentOptions(), 0.10, rb);
        ImageCache images;
        ImageTokenCache tokens(*encoders[0], images);
        attach_images(&with_images, ptrs, images, aug, &ra);
        attach_images(&with_tokens, ptrs, images, aug, &rb, &tokens);
        EXPECT_EQ(ra.uniform(), rb.uniform());  // the same draws
        EXPECT_FALSE(with_tokens.input.src_image.defined());
        ASSERT_EQ(with_tokens.input.src_image_tokens.sizes(),
                  (std::vector<int64_t>{4, 300, 128}));  // 160×120 at stride 8
        EXPECT_EQ(tokens.size(), perturb ? 4u : 8u);  // a perturbed view is not kept

        const auto run = [&](const TrainingBatch& b) {
            model->module().zero_grad();
            const models::BackboneOutput out = model->forward(b.input);
            out.logits.sum().backward();
            std::vector<torch::Tensor> grads;
            for (const auto& p : model->module().parameters()) {
                if (!p.requires_grad()) continue;  // the frozen encoder
                // Parameters off the logits' path (e.g. PointDSC's σ) get no gradient.
                grads.push_back(p.grad().defined() ? p.grad().clone() : torch::zeros_like(p));
            }
            return std::make_pair(out.logits.detach().clone(), grads);
        };
        const auto [logits_a, grads_a] = run(with_images);
        const auto [logits_b, grads_b] = run(with_tokens);
        EXPECT_LT((logits_a - logits_b).abs().max().item<double>(), 1e-4) << perturb;
        ASSERT_EQ(grads_a.size(), grads_b.size());
        double worst = 0;
        for (size_t k = 0; k < grads_a.size(); ++k) {
            const double scale = 1e-3 + grads_a[k].abs().max().item<double>();
            worst = std::max(worst, (grads_a[k] - grads_b[k]).abs().max().item<double>() / scale);
        }
        EXPECT_LT(worst, 1e-3) << perturb;
    }

    // A trainable encoder: no cache, and tokens in a recorded forward are refused.
    torch::manual_seed(3);
    const auto trainable = models::make_backbone("pointdsc", config);
    const auto enc = find_image_encoders(trainable->module());
    ImageCache images;
    EXPECT_THROW(ImageTokenCache(*enc[0], images), InvalidArgument);
    Rng r(1);
    TrainingBatch b = make_batch(ptrs, 32, AugmentOptions(), 0.10, r);
    ImageTokenCache frozen_tokens(*encoders[0], images);
    attach_images(&b, ptrs, images, {}, &r, &frozen_tokens);
    try {
        trainable->forward(b.input);
        FAIL() << "no error";
    } catch (const InvalidArgument& e) {
        EXPECT_THAT(e.what(), HasSubstr("need a frozen encoder"));
    }
    torch::NoGradGuard no_grad;  // without autograd they stand in for the encoder's forward
    EXPECT_NO_THROW(trainable->forward(b.input));
}

TEST(GMFTraining, PairsWithoutViewsAreRefusedBeforeTraining) {
    const fs::path dir = test::scratch_dir();
    TrainOptions o = fixtures::tiny_options("pointdsc", dir / "run");
    o.backbone.gmf = true;
    const auto train = fixtures::synthetic_pairs(4, 64, 0.35, 1);  // no images
    try {
        train_on(o, train, {});
        FAIL() << "no error";
    } catch (const IoError& e) {
        EXPECT_THAT(e.what(), HasSubstr("--gmf on needs"));
        EXPECT_THAT(e.what(), HasSubstr("fixture-0 pair (0, 1)"));
    }
    EXPECT_FALSE(fs::exists(dir / "run" / "last.pt"));
}

}  // namespace
}  // namespace gmf::training
