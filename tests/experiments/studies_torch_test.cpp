// SPDX-License-Identifier: MIT
// The studies as library calls (experiments/studies.hpp, timing.hpp) on a small fragment dataset
// with views: their typed rows, comparisons and the details the report draws, the models they
// train within a budget and reuse, and their errors. The CLI's own tests
// (tests/apps/experiment_cli_torch_test.cpp) check the files and the printed tables.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>

#include "gmf/core/error.hpp"
#include "gmf/experiments.hpp"
#include "test_data.hpp"
#include "training/training_fixtures.hpp"

namespace gmf::experiments {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

// A fragment dataset with views under DIR/data (train, val, test; one pair), an empty models folder,
// and options sized to train tiny pointcn models in seconds.
ExperimentOptions tiny_study(const fs::path& dir) {
    training::fixtures::write_fragment_dataset(dir / "data", {"train", "val", "test"});
    training::fixtures::write_fragment_views(dir / "data", {"train", "val", "test"});
    fs::create_directories(dir / "none");
    ExperimentOptions o;
    o.data = dir / "data";
    o.models = dir / "none";
    o.out = dir / "out";
    o.ransac_iterations = 1000;
    o.threads = 1;
    o.progress = false;
    o.train.epochs = 1;
    o.train.steps_per_epoch = 1;
    o.train.batch_size = 1;
    o.train.correspondences = 64;
    o.train.layers = 1;
    o.train.channels = 8;
    o.backbones = {"pointcn"};
    return o;
}

TEST(Studies, GeneralizationTrainsWhatIsMissingAndReturnsTypedRows) {
    ExperimentOptions o = tiny_study(test::scratch_dir());
    // Without --train's budget the study has no model at all: an error that says how to get them.
    try {
        generalization_study(o);
        ADD_FAILURE() << "no error without models";
    } catch (const IoError& e) {
        EXPECT_THAT(e.what(), HasSubstr("no backbone has both"));
        EXPECT_THAT(e.what(), HasSubstr("--train"));
    }

    o.train.enabled = true;
    const ExperimentReport r = generalization_study(o);
    EXPECT_EQ(r.name, "generalization");
    EXPECT_TRUE(fs::exists(o.out / "models" / "pointcn" / "best.pt"));
    EXPECT_TRUE(fs::exists(o.out / "models" / "pointcn+gmf" / "best.pt"));
    ASSERT_EQ(r.rows.size(), 3u);
    EXPECT_EQ(r.rows[0].label, "ransac-1k / 3DMatch");
    EXPECT_EQ(r.rows[0].method, "ransac");
    EXPECT_EQ(r.rows[1].condition, "Wo");
    EXPECT_EQ(r.rows[2].condition, "W");
    EXPECT_EQ(r.rows[2].label, "pointcn+gmf / 3DMatch");
    for (const auto& row : r.rows) {
        EXPECT_EQ(row.result.summary.pairs, 1u) << row.label;
        ASSERT_EQ(row.result.details.size(), 1u) << row.label;
        EXPECT_EQ(row.result.details[0].correspondences.size(),
                  row.result.pairs[0].num_correspondences);
    }
    // A learned row's detail carries its inlier probabilities, one per correspondence, in [0, 1].
    const auto& probability = r.rows[2].result.details[0].estimate.inlier_probability;
    ASSERT_EQ(probability.size(), r.rows[2].result.details[0].correspondences.size());
    for (double p : probability) {
        EXPECT_GE(p, 0.0);
        EXPECT_LE(p, 1.0);
    }
    // ... and their ranking of the ground truth's inliers; RANSAC gives no probabilities.
    const double auc = r.rows[2].result.pairs[0].weight_auc;
    EXPECT_GE(auc, 0.0);
    EXPECT_LE(auc, 1.0);
    EXPECT_EQ(r.rows[2].result.summary.weight_auc, auc);
    EXPECT_TRUE(std::isnan(r.rows[0].result.pairs[0].weight_auc));
    ASSERT_EQ(r.comparisons.size(), 1u);
    EXPECT_EQ(r.comparisons[0].method, "pointcn / 3DMatch");
    EXPECT_EQ(r.comparisons[0].with_images.f1, r.rows[2].result.summary.f1);
    EXPECT_EQ(r.comparisons[0].without_images.f1, r.rows[1].result.summary.f1);

    // A second run finds the models it trained and gives the same numbers.
    const ExperimentReport again = run_study("generalization", o);
    ASSERT_EQ(again.rows.size(), 3u);
    for (std::size_t k = 0; k < 3; ++k) {
        EXPECT_EQ(again.rows[k].result.pairs[0].T_tgt_src, r.rows[k].result.pairs[0].T_tgt_src)
            << r.rows[k].label;
    }
    // What changes every row is said above the table and kept in the JSON.
    o.max_correspondences = 40;
    const ExperimentReport sampled = study_report(o, "generalization", "intro.");
    EXPECT_THAT(sampled.settings, HasSubstr("sampled to 40."));
    EXPECT_EQ(sampled.settings_json["max_correspondences"], 40);
}

TEST(Studies, RobustnessRowsPerturbTheTargetViewAndTimingTimesEachComponent) {
    ExperimentOptions o = tiny_study(test::scratch_dir());
    o.train.enabled = true;
    const ExperimentReport n = noise_study(o);
    ASSERT_EQ(n.rows.size(), 4u);  // none, random, salt, gaussian
    EXPECT_EQ(n.rows[0].condition, "none");
    EXPECT_EQ(n.rows[1].label.rfind("pointcn+gmf [random", 0), 0u) << n.rows[1].label;
    EXPECT_TRUE(n.comparisons.empty());

    o.timing_sizes = {64};
    o.timing_repetitions = 1;
    const TimingStudy t = timing_study(o);
    EXPECT_EQ(t.timing.rows.size(), 8u);  // the paper's eight components
    for (const auto& row : t.timing.rows) {
        EXPECT_EQ(row.n, 64);
        EXPECT_GT(row.ms, 0.0) << row.component;
    }
    EXPECT_THAT(t.pair, HasSubstr("1 threads, median of 1 runs"));
    EXPECT_THAT(timing_markdown(t), HasSubstr("| one Fusion-2 (LCPE included) | 64 |"));
    EXPECT_EQ(timing_json(t)["rows"].size(), 8u);
    EXPECT_THROW(run_study("tables", o), InvalidArgument);
}

}  // namespace
}  // namespace gmf::experiments
