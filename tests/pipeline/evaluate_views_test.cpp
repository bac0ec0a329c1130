// SPDX-License-Identifier: MIT
// evaluate_dataset and the pairs' views: an estimator that needs images gets each pair's two
// reference views (perturbed when the robustness study asks), one that does not gets none, a
// missing view is an error naming the file, and --with-images-only drops such pairs.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <numeric>

#include "gmf/core/error.hpp"
#include "gmf/data/synth.hpp"
#include "gmf/io/image.hpp"
#include "gmf/pipeline/evaluate_dataset.hpp"
#include "test_data.hpp"
#include "synth_options.hpp"

namespace gmf::pipeline {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

double views_mean(const ColorImage& im) {
    return std::accumulate(im.data.begin(), im.data.end(), 0.0) /
           static_cast<double>(im.data.size());
}

struct SeenViews {
    std::vector<double> src_mean, tgt_mean;
    std::vector<std::string> src_name, tgt_name;
};

// An "estimator" that records what it was shown and returns no transform.
estimators::CorrespondenceEstimator recording_estimator(std::shared_ptr<SeenViews> seen,
                                                        bool needs_images) {
    estimators::CorrespondenceEstimator e;
    e.needs_images = needs_images;
    e.function = [seen](const Correspondences&, const PairViews& v) {
        seen->src_mean.push_back(v.src_image.empty() ? -1 : views_mean(v.src_image));
        seen->tgt_mean.push_back(v.tgt_image.empty() ? -1 : views_mean(v.tgt_image));
        seen->src_name.push_back(v.src_name);
        seen->tgt_name.push_back(v.tgt_name);
        estimators::RegistrationResult r;
        r.reason = "recording only";
        return r;
    };
    return e;
}

class EvaluateViews : public ::testing::Test {
   protected:
    void SetUp() override {
        root_ = test::scratch_dir() / "synth";
        data::SynthOptions o = test::small_synth(2, 4, 2, 96, 72, 4, 1);
        o.train_fraction = 1.0;
        o.val_fraction = 0.0;
        data::generate_synthetic_dataset(root_, o, false);
        split_ = data::resolve_split(root_, "train");
    }
    EvaluateOptions options(std::shared_ptr<SeenViews> seen, bool needs_images) const {
        EvaluateOptions e;
        e.progress = false;
        e.registration.method = "recorder";
        e.registration.estimator = recording_estimator(std::move(seen), needs_images);
        return e;
    }
    fs::path root_, split_;
};

TEST_F(EvaluateViews, AnEstimatorThatNeedsImagesGetsThePairsViews) {
    const data::FragmentDataset ds(split_);
    ASSERT_GT(ds.pairs().size(), 0u);
    auto seen = std::make_shared<SeenViews>();
    evaluate_dataset(ds, options(seen, true));
    ASSERT_EQ(seen->src_mean.size(), ds.pairs().size());
    for (std::size_t k = 0; k < ds.pairs().size(); ++k) {
        const auto& p = ds.pairs()[k];
        EXPECT_EQ(seen->src_name[k], p.src_image.string());  // source = fragment j
        EXPECT_DOUBLE_EQ(seen->src_mean[k], views_mean(io::read_color_image(p.src_image)));
        EXPECT_DOUBLE_EQ(seen->tgt_mean[k], views_mean(io::read_color_image(p.tgt_image)));
    }
    // A geometry-only estimator is shown no image at all.
    auto blind = std::make_shared<SeenViews>();
    evaluate_dataset(ds, options(blind, false));
    for (double m : blind->src_mean) EXPECT_EQ(m, -1);
}

TEST_F(EvaluateViews, TheRobustnessStudyPerturbsOneViewSeededPerPair) {
    const data::FragmentDataset ds(split_);
    auto seen = std::make_shared<SeenViews>();
    EvaluateOptions e = options(seen, true);
    e.view_perturbation = data::ImagePerturbation::parse("even:0.5-0.5");  // a fixed factor
    e.perturbed_view = 1;
    evaluate_dataset(ds, e);
    for (std::size_t k = 0; k < ds.pairs().size(); ++k) {
        const auto& p = ds.pairs()[k];
        EXPECT_DOUBLE_EQ(seen->src_mean[k], views_mean(io::read_color_image(p.src_image)));
        // Halving each value rounds half up: within half a level of half the mean.
        EXPECT_NEAR(seen->tgt_mean[k], 0.5 * views_mean(io::read_color_image(p.tgt_image)), 0.5);
    }
    // Noise is seeded by the pair: the same run gives the same views.
    auto a = std::make_shared<SeenViews>(), b = std::make_shared<SeenViews>();
    EvaluateOptions ea = options(a, true), eb = options(b, true);
    ea.view_perturbation = eb.view_perturbation = data::ImagePerturbation::parse("gaussian:15");
    ea.perturbed_view = eb.perturbed_view = 0;
    evaluate_dataset(ds, ea);
    evaluate_dataset(ds, eb);
    EXPECT_EQ(a->src_mean, b->src_mean);
    EXPECT_NE(a->src_mean, seen->src_mean);
    e.perturbed_view = 2;
    EXPECT_THROW(evaluate_dataset(ds, e), InvalidArgument);
}

TEST_F(EvaluateViews, AMissingViewIsAnErrorOrThePairIsDropped) {
    const data::FragmentDataset all(split_);
    const auto& first = all.pairs().front();
    fs::remove(first.tgt_image);
    auto seen = std::make_shared<SeenViews>();
    const data::FragmentDataset ds(split_);
    try {
        evaluate_dataset(ds, options(seen, true));
        FAIL() << "no error";
    } catch (const IoError& e) {
        EXPECT_THAT(e.what(), HasSubstr(first.scene));
        EXPECT_THAT(e.what(), HasSubstr("cloud_bin_" + std::to_string(first.i) + ".color.png"));
        EXPECT_THAT(e.what(), HasSubstr("does not exist"));
    }
    // keep_going: the pairs that need the missing view fail with that error, the others run.
    {
        auto going = std::make_shared<SeenViews>();
        EvaluateOptions e = options(going, true);
        e.keep_going = true;
        const EvaluateResult r = evaluate_dataset(ds, e);
        ASSERT_EQ(r.pairs.size(), ds.pairs().size());
        ASSERT_EQ(r.rss_mib.size(), ds.pairs().size());
        std::size_t failed = 0;
        for (const auto& p : r.pairs) {
            const bool needs_it = p.scene == first.scene && (p.i == first.i || p.j == first.i);
            EXPECT_EQ(p.error, needs_it) << p.scene << " " << p.j << "-" << p.i;
            if (p.error) {
                ++failed;
                EXPECT_THAT(p.reason, HasSubstr("error: "));
                EXPECT_THAT(p.reason, HasSubstr(".color.png"));
                EXPECT_FALSE(p.success);
            }
        }
        EXPECT_GT(failed, 0u);
        EXPECT_EQ(r.errors, failed);
        EXPECT_EQ(going->src_name.size(), ds.pairs().size() - failed);  // the others ran
        EXPECT_GT(r.rss_mib.back(), 0.0);
    }
    data::FragmentDatasetOptions only;
    only.with_images_only = true;
    const data::FragmentDataset kept(split_, only);
    std::size_t without = 0;
    for (const auto& p : all.pairs()) {
        without += p.scene == first.scene && (p.i == first.i || p.j == first.i);
    }
    EXPECT_GT(without, 0u);
    EXPECT_EQ(kept.pairs().size(), all.pairs().size() - without);

    // Texture-missing mode: the fragment's view is rendered from its cloud, once, and only that
    // fragment's; the others are still the files.
    auto shown = std::make_shared<SeenViews>();
    EvaluateOptions render = options(shown, true);
    render.render_missing_views = true;
    const EvaluateResult r = evaluate_dataset(ds, render);
    EXPECT_EQ(r.rendered_views, 1u);
    ASSERT_EQ(shown->tgt_name.size(), ds.pairs().size());
    std::size_t shown_rendered = 0;
    for (std::size_t k = 0; k < ds.pairs().size(); ++k) {
        const auto& p = ds.pairs()[k];
        const bool missing = p.scene == first.scene;
        for (const auto* name : {&shown->src_name[k], &shown->tgt_name[k]}) {
            if (name->rfind("rendered from ", 0) == 0) {
                ++shown_rendered;
                EXPECT_TRUE(missing);
                EXPECT_THAT(*name, HasSubstr("cloud_bin_" + std::to_string(first.i) + ".ply"));
            }
        }
        if (!missing) EXPECT_EQ(shown->src_name[k], p.src_image.string());
    }
    EXPECT_EQ(shown_rendered, without);
    // A rendered view is a real picture of the fragment: not blank.
    for (std::size_t k = 0; k < ds.pairs().size(); ++k) {
        if (shown->tgt_name[k].rfind("rendered from ", 0) == 0) EXPECT_GT(shown->tgt_mean[k], 1.0);
    }
}

}  // namespace
}  // namespace gmf::pipeline
