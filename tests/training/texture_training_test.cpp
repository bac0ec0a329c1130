// SPDX-License-Identifier: MIT
// The texture baselines and the pixel-reading GMF variants through the training and inference
// plumbing (issue 4 items 5, 6a, 6b): each view's camera from camera-intrinsics.txt beside it, the
// end points' pixels computed before the augmentation and exchanged with the clouds, a texture
// model that trains, validates, is saved as one and is rebuilt as one by the learned estimator,
// which then needs the views' cameras.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <fstream>

#include "gmf/core/error.hpp"
#include "gmf/io/image.hpp"
#include "gmf/models/pixel_projection.hpp"
#include "gmf/models/state_dict.hpp"
#include "gmf/training/batch.hpp"
#include "gmf/training/checkpoint.hpp"
#include "gmf/models/inference.hpp"
#include "gmf/pipeline/learned_estimator.hpp"
#include "gmf/training/trainer.hpp"
#include "test_data.hpp"
#include "training/training_fixtures.hpp"

namespace gmf::training {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

ColorImage textrain_image(int w, int h, std::uint64_t seed) {
    Rng rng(seed);
    ColorImage im;
    im.width = w;
    im.height = h;
    im.data.resize(static_cast<size_t>(w) * h * 3);
    for (auto& v : im.data) v = static_cast<std::uint8_t>(rng.index(256));
    return im;
}

void textrain_intrinsics(const fs::path& dir, double f, double cx, double cy) {
    fs::create_directories(dir);
    std::ofstream(dir / "camera-intrinsics.txt")
        << f << " 0 " << cx << "\n0 " << f << " " << cy << "\n0 0 1\n";
}

// Pairs with an 80×60 view per side: source views in dir/src (f = 40), target views in dir/tgt
// (f = 60), each folder with its camera-intrinsics.txt.
std::vector<PairSample> textrain_pairs(const fs::path& dir, int count, int n, std::uint64_t seed) {
    auto pairs = fixtures::synthetic_pairs(count, n, 0.4, seed);
    textrain_intrinsics(dir / "src", 40, 39.5, 29.5);
    textrain_intrinsics(dir / "tgt", 60, 39.5, 29.5);
    for (size_t k = 0; k < pairs.size(); ++k) {
        const std::string name = std::to_string(seed) + "_" + std::to_string(k) + ".png";
        pairs[k].src_image = dir / "src" / name;
        pairs[k].tgt_image = dir / "tgt" / name;
        io::write_png(pairs[k].src_image, textrain_image(80, 60, seed + 2 * k));
        io::write_png(pairs[k].tgt_image, textrain_image(80, 60, seed + 2 * k + 1));
    }
    return pairs;
}

TEST(TextureTraining, CamerasComeFromTheIntrinsicsBesideTheView) {
    const fs::path dir = test::scratch_dir();
    const auto pairs = textrain_pairs(dir, 1, 10, 3);
    ImageCache images;
    const ViewCamera& c = images.camera(pairs[0].tgt_image);
    EXPECT_EQ(c.K.width, 80);
    EXPECT_EQ(c.K.height, 60);
    EXPECT_DOUBLE_EQ(c.K.fx, 60.0);
    EXPECT_DOUBLE_EQ(images.camera(pairs[0].src_image).K.fy, 40.0);
    fs::remove(dir / "src" / "camera-intrinsics.txt");
    ImageCache fresh;
    try {
        fresh.camera(pairs[0].src_image);
        FAIL() << "no error";
    } catch (const IoError& e) {
        EXPECT_THAT(e.what(), HasSubstr("camera-intrinsics.txt"));
    }
}

TEST(TextureTraining, PixelsAreProjectedBeforeTheAugmentationAndFollowTheSwap) {
    const fs::path dir = test::scratch_dir();
    const auto pairs = textrain_pairs(dir, 8, 40, 5);
    std::vector<const PairSample*> ptrs;
    std::vector<PairCameras> cams;
    ImageCache images;
    for (const auto& p : pairs) {
        ptrs.push_back(&p);
        cams.push_back({images.camera(p.src_image), images.camera(p.tgt_image)});
    }
    // Only the exchange: the points stay in their fragments' frames, so their pixels can be
    // recomputed from the batch; source and target cameras differ (f 40 vs 60).
    AugmentOptions swap_only;
    swap_only.max_rotation = swap_only.max_translation = swap_only.max_noise = 0;
    Rng rng(9);
    const TrainingBatch b = make_batch(ptrs, 32, swap_only, 0.10, rng, &cams);
    ASSERT_EQ(b.input.src_pixels.sizes(), (std::vector<int64_t>{8, 32, 2}));
    int swapped = 0;
    for (int64_t k = 0; k < 8; ++k) {
        const bool s = b.swapped[static_cast<size_t>(k)];
        swapped += s;
        const PairCameras& c = cams[static_cast<size_t>(k)];
        // The batch's points are float32: the same pixels up to their rounding.
        EXPECT_TRUE(torch::allclose(b.input.src_pixels[k],
                                    models::project_to_grid(b.input.src[k], s ? c.tgt : c.src),
                                    1e-5, 1e-6))
            << k;
        EXPECT_TRUE(torch::allclose(b.input.tgt_pixels[k],
                                    models::project_to_grid(b.input.tgt[k], s ? c.src : c.tgt),
                                    1e-5, 1e-6))
            << k;
    }
    EXPECT_GT(swapped, 0);
    EXPECT_LT(swapped, 8);
    // Some end points are seen, some are not (x up to 2 m at z < 1 m leaves the 80×60 view).
    const double seen = models::pixel_visible(b.input.src_pixels).to(torch::kFloat).mean().item<double>();
    EXPECT_GT(seen, 0.05);
    EXPECT_LT(seen, 0.95);
    // The cameras draw nothing: with the full augmentation the batch is the one without them.
    Rng r1(11), r2(11);
    const TrainingBatch with = make_batch(ptrs, 32, AugmentOptions(), 0.10, r1, &cams);
    const TrainingBatch without = make_batch(ptrs, 32, AugmentOptions(), 0.10, r2);
    EXPECT_TRUE(torch::equal(with.input.corr, without.input.corr));
    EXPECT_TRUE(torch::equal(with.labels, without.labels));
    EXPECT_FALSE(without.input.src_pixels.defined());
}

TEST(TextureTraining, AnRgbModelTrainsValidatesAndIsRebuiltAsOne) {
    const fs::path dir = test::scratch_dir();
    const auto train = textrain_pairs(dir / "img", 4, 64, 31);
    const auto val = textrain_pairs(dir / "img", 2, 64, 32);
    TrainOptions o = fixtures::tiny_options("pointdsc", dir / "run");
    o.backbone.texture_concat = models::TextureConcat::kRgb;
    o.epochs = 1;
    const TrainResult r = train_on(o, train, val);
    ASSERT_EQ(r.epochs.size(), 1u);
    EXPECT_EQ(r.epochs[0].skipped_steps, 0u);
    EXPECT_TRUE(r.epochs[0].validated);
    EXPECT_EQ(r.epochs[0].val_pairs, 2u);
    const Checkpoint ck = read_checkpoint(r.last);
    EXPECT_EQ(ck.meta["config"]["texture_concat"].get<std::string>(), "rgb");
    EXPECT_EQ(ck.meta["options"]["texture_concat"].get<std::string>(), "rgb");
    int64_t layer0_width = 0;
    for (const auto& [key, t] : ck.weights) {
        if (key == "encoder.layer0.weight") layer0_width = t.size(1);
    }
    EXPECT_EQ(layer0_width, 12);

    const estimators::CorrespondenceEstimator estimate =
        fixtures::checkpoint_estimator("pointdsc", r.last);
    EXPECT_TRUE(estimate.needs_images);
    PairViews views = fixtures::pair_views(val[0]);
    try {
        estimate(val[0].correspondences, views);
        FAIL() << "no error";
    } catch (const InvalidArgument& e) {
        EXPECT_THAT(e.what(), HasSubstr("camera"));
    }
    ImageCache images;
    views.src_camera = images.camera(val[0].src_image);
    views.tgt_camera = images.camera(val[0].tgt_image);
    EXPECT_EQ(estimate(val[0].correspondences, views).inlier_mask.size(),
              val[0].correspondences.size());
    // infer_correspondences without cameras names the missing field.
    auto model = load_backbone("pointdsc", r.last);
    try {
        infer_correspondences(*model, val[0].correspondences, images.get(val[0].src_image),
                              images.get(val[0].tgt_image));
        FAIL() << "no error";
    } catch (const InvalidArgument& e) {
        EXPECT_THAT(e.what(), HasSubstr("src_pixels"));
    }
}

TEST(TextureTraining, TheDefaultRunLogsTheOptionsAsBefore) {
    const TrainOptions d = TrainOptions::for_model("pointdsc");
    const nlohmann::json j = d.to_json();
    EXPECT_FALSE(j.contains("texture_concat"));
    EXPECT_FALSE(j.contains("gmf_lcpe_order"));
    EXPECT_FALSE(j.contains("gmf_pixel_pe"));
    TrainOptions m = d;
    m.backbone.gmf = true;
    m.backbone.gmf_lcpe_order = models::LCPEOrder::kMorton;
    EXPECT_EQ(m.to_json().at("gmf_lcpe_order").get<std::string>(), "morton");
    m.backbone.texture_concat = models::TextureConcat::kRgb;
    EXPECT_THROW(m.validate(), InvalidArgument);  // a baseline is not combined with GMF
}

}  // namespace
}  // namespace gmf::training
