// SPDX-License-Identifier: MIT
// The trainer on small prepared pairs: learning, seed-determinism, resume, logs, bad input.
#include "gmf/training/trainer.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "gmf/core/error.hpp"
#include "gmf/training/checkpoint.hpp"
#include "test_data.hpp"
#include "training/training_fixtures.hpp"

namespace gmf::training {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

std::string trainer_test_read(const fs::path& p) {
    std::ifstream in(p);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

TEST(Trainer, AFewStepsReduceTheLossOfEveryBackbone) {
    // Four pairs of 64 correspondences, all of them in every batch and no augmentation: the
    // same batch each step, which 30 Adam steps must fit much better than the first ones did.
    const auto train = fixtures::synthetic_pairs(4, 64, 0.35, 1);
    const auto val = fixtures::synthetic_pairs(2, 64, 0.35, 2);
    for (const char* model : {"pointcn", "pointdsc", "3dregnet"}) {
        const fs::path dir = test::scratch_dir() / model;
        TrainOptions o = fixtures::tiny_options(model, dir);
        o.augment.enabled = false;
        o.learning_rate = 3e-3;
        o.epochs = 3;
        o.steps_per_epoch = 10;
        const TrainResult r = train_on(o, train, val);
        ASSERT_EQ(r.epochs.size(), 3u) << model;
        EXPECT_EQ(r.epochs.front().skipped_steps, 0u) << model;
        EXPECT_LT(r.epochs.back().loss, 0.8 * r.epochs.front().loss) << model;
        EXPECT_TRUE(r.epochs.back().validated);
        EXPECT_EQ(r.epochs.back().val_pairs, 2u);
        // The learning rate decays by lr_decay per epoch.
        EXPECT_DOUBLE_EQ(r.epochs[2].learning_rate, o.learning_rate * 0.99 * 0.99);
    }
}

// 3dregnet's solver is an inference option: the same seed trains the same steps with either, but
// validation (hence best.pt) scores the one asked for. The weighted Procrustes of the classifier's
// weights finds these clean 35%-inlier pairs long before the pose head has learned to regress.
TEST(Trainer, RegNetSolverIsWhatValidationScores) {
    const auto train = fixtures::synthetic_pairs(4, 64, 0.35, 1);
    const auto val = fixtures::synthetic_pairs(4, 64, 0.35, 2);
    std::vector<TrainResult> runs;
    for (const auto solver : {models::RegNet3DSolver::kRegression,
                              models::RegNet3DSolver::kWeightedSVD}) {
        TrainOptions o =
            fixtures::tiny_options("3dregnet", test::scratch_dir() / models::name_of(solver));
        o.augment.enabled = false;
        o.learning_rate = 3e-3;
        o.epochs = 2;
        o.steps_per_epoch = 10;
        o.backbone.inference.regnet3d_solver = solver;
        EXPECT_EQ(o.to_json().contains("regnet3d_solver"),
                  solver == models::RegNet3DSolver::kWeightedSVD);
        runs.push_back(train_on(o, train, val));
    }
    const EpochRecord &regression = runs[0].epochs.back(), &svd = runs[1].epochs.back();
    EXPECT_EQ(regression.step_losses, svd.step_losses);
    std::printf("val RR / RE: regression %.3f / %.2f deg, svd %.3f / %.2f deg\n", regression.val_rr,
                regression.val_re_deg, svd.val_rr, svd.val_re_deg);
    EXPECT_GT(svd.val_rr, regression.val_rr);

    TrainOptions bad = fixtures::tiny_options("pointcn", test::scratch_dir() / "bad");
    bad.backbone.inference.regnet3d_solver = models::RegNet3DSolver::kWeightedSVD;
    try {
        bad.validate();
        FAIL() << "no error";
    } catch (const InvalidArgument& e) {
        EXPECT_THAT(e.what(), HasSubstr("regnet3d_solver"));
        EXPECT_THAT(e.what(), HasSubstr("only 3dregnet"));
    }
    bad.model = "3dregnet";
    EXPECT_NO_THROW(bad.validate());
    EXPECT_EQ(bad.to_json().at("regnet3d_solver"), "svd");
    // The names flags and option files use; any other is no solver.
    EXPECT_EQ(models::regnet3d_solver_from_name("svd"), models::RegNet3DSolver::kWeightedSVD);
    EXPECT_EQ(models::regnet3d_solver_from_name("regression"), models::RegNet3DSolver::kRegression);
    EXPECT_FALSE(models::regnet3d_solver_from_name("ransac"));
}

// DGR trains with its own recipe (SGD, BCE + its Procrustes loss through the weighted Procrustes)
// on a thin ResUNet (C = 16: widths 4/8/16/32).
TEST(Trainer, DGRTrainsWithBCEAndItsProcrustesLoss) {
    const auto train = fixtures::synthetic_pairs(4, 64, 0.35, 1);
    const auto val = fixtures::synthetic_pairs(2, 64, 0.35, 2);
    const fs::path dir = test::scratch_dir() / "dgr";
    TrainOptions o = fixtures::tiny_options("dgr", dir);
    EXPECT_EQ(o.optimizer, "sgd");
    EXPECT_EQ(o.losses.transformation, 1.0);
    o.augment.enabled = false;
    o.learning_rate = 0.1;
    o.epochs = 3;
    o.steps_per_epoch = 10;
    const TrainResult r = train_on(o, train, val);
    ASSERT_EQ(r.epochs.size(), 3u);
    EXPECT_LT(r.epochs.front().skipped_steps, 10u);
    EXPECT_TRUE(std::isfinite(r.epochs.back().transformation));
    EXPECT_LT(r.epochs.back().loss, 0.8 * r.epochs.front().loss);
}

TEST(Trainer, SameSeedSameLossesAndWeights) {
    const auto train = fixtures::synthetic_pairs(6, 80, 0.3, 3);
    const fs::path dir = test::scratch_dir();
    TrainOptions o = fixtures::tiny_options("pointdsc", dir / "a");
    const TrainResult a = train_on(o, train, {});
    o.out = dir / "b";
    const TrainResult b = train_on(o, train, {});
    o.out = dir / "c";
    o.seed = 1;
    const TrainResult c = train_on(o, train, {});
    ASSERT_EQ(a.epochs.size(), b.epochs.size());
    for (size_t e = 0; e < a.epochs.size(); ++e) {
        EXPECT_EQ(a.epochs[e].step_losses, b.epochs[e].step_losses) << "epoch " << e + 1;
    }
    EXPECT_NE(a.epochs[0].step_losses, c.epochs[0].step_losses);
    const auto wa = read_checkpoint(a.last).weights, wb = read_checkpoint(b.last).weights;
    ASSERT_EQ(wa.size(), wb.size());
    for (size_t i = 0; i < wa.size(); ++i) EXPECT_TRUE(torch::equal(wa[i].second, wb[i].second));
    EXPECT_FALSE(fs::exists(a.best));  // no validation split: no best.pt
}

TEST(Trainer, ResumeContinuesExactlyAsTheUninterruptedRun) {
    const auto train = fixtures::synthetic_pairs(6, 80, 0.3, 4);
    const auto val = fixtures::synthetic_pairs(2, 80, 0.3, 5);
    const fs::path dir = test::scratch_dir();
    TrainOptions o = fixtures::tiny_options("pointcn", dir / "straight");
    o.epochs = 3;
    const TrainResult straight = train_on(o, train, val);

    o.out = dir / "resumed";
    o.epochs = 2;
    train_on(o, train, val);
    o.epochs = 3;
    EXPECT_THROW(train_on(o, train, val), InvalidArgument);  // the folder holds a run
    o.resume = true;
    const TrainResult resumed = train_on(o, train, val);
    EXPECT_EQ(resumed.start_epoch, 2);
    ASSERT_EQ(resumed.epochs.size(), 3u);
    EXPECT_EQ(resumed.epochs[2].step_losses, straight.epochs[2].step_losses);
    EXPECT_EQ(resumed.epochs[2].val_rr, straight.epochs[2].val_rr);
    EXPECT_EQ(resumed.epochs[2].val_f1, straight.epochs[2].val_f1);
    // The logits' ranking of the val inliers is recorded every epoch, and resumes exactly too.
    for (const auto& e : straight.epochs) {
        EXPECT_GE(e.val_weight_auc, 0.0);
        EXPECT_LE(e.val_weight_auc, 1.0);
    }
    EXPECT_EQ(resumed.epochs[2].val_weight_auc, straight.epochs[2].val_weight_auc);
    // So is the hard AUC (against the strongest wrong hypothesis' false matches), where the val
    // pairs have such a hypothesis.
    const auto same_or_both_nan = [](double a, double b) {
        return a == b || (std::isnan(a) && std::isnan(b));
    };
    EXPECT_TRUE(same_or_both_nan(resumed.epochs[2].val_hard_auc, straight.epochs[2].val_hard_auc));
    EXPECT_EQ(resumed.epochs[2].val_outvoted, straight.epochs[2].val_outvoted);
    const auto ws = read_checkpoint(straight.last).weights;
    const auto wr = read_checkpoint(resumed.last).weights;
    for (size_t i = 0; i < ws.size(); ++i) EXPECT_TRUE(torch::equal(ws[i].second, wr[i].second));
    EXPECT_EQ(resumed.best_epoch, straight.best_epoch);
    // The logs hold the whole run, resumed epochs included.
    const std::string csv = trainer_test_read(dir / "resumed" / "log.csv");
    EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 4);  // header + 3 epochs
    const auto log = nlohmann::json::parse(trainer_test_read(dir / "resumed" / "log.json"));
    EXPECT_EQ(log["epochs"].size(), 3u);
    EXPECT_EQ(log["epochs"][2]["val_weight_AUC"].get<double>(), straight.epochs[2].val_weight_auc);
    // A record written before the field existed reads as NaN, so older runs still resume.
    auto old_record = log["epochs"][0];
    old_record.erase("val_weight_AUC");
    EXPECT_TRUE(std::isnan(epoch_from_json(old_record, "old log.json").val_weight_auc));

    // Other run-defining options are refused, naming the option.
    o.batch_size = 2;
    o.epochs = 4;
    try {
        train_on(o, train, val);
        FAIL() << "no error";
    } catch (const InvalidArgument& e) {
        EXPECT_THAT(e.what(), HasSubstr("'batch_size'"));
    }
    o.out = dir / "empty";
    EXPECT_THROW(train_on(o, train, val), IoError);  // nothing to resume
}

// init_weights starts a new run from a checkpoint's weights: its first step's loss is the loss
// the trained model has (far below a fresh model's), and a checkpoint of another backbone or width
// is refused by name.
TEST(Trainer, InitWeightsStartsANewRunFromACheckpoint) {
    const auto train = fixtures::synthetic_pairs(4, 64, 0.35, 8);
    const fs::path dir = test::scratch_dir();
    TrainOptions o = fixtures::tiny_options("pointcn", dir / "first");
    o.augment.enabled = false;
    o.learning_rate = 3e-3;
    o.epochs = 3;
    o.steps_per_epoch = 10;
    const TrainResult first = train_on(o, train, {});
    const double fresh = first.epochs.front().step_losses.front();
    const double trained = first.epochs.back().step_losses.back();
    ASSERT_LT(trained, 0.8 * fresh);

    o.out = dir / "second";
    o.epochs = 1;
    o.init_weights = first.last;
    const TrainResult second = train_on(o, train, {});
    EXPECT_EQ(second.start_epoch, 0);
    ASSERT_EQ(second.epochs.size(), 1u);
    EXPECT_LT(second.epochs.front().step_losses.front(), 0.5 * (fresh + trained));

    o.out = dir / "other-model";
    o.model = "pointdsc";
    try {
        train_on(o, train, {});
        FAIL() << "no error";
    } catch (const InvalidArgument& e) {
        EXPECT_THAT(e.what(), HasSubstr("trained as 'pointcn'"));
    }
    o.out = dir / "other-width";
    o.model = "pointcn";
    o.backbone.num_channels = 8;  // tiny_options' width is 16
    EXPECT_THROW(train_on(o, train, {}), Error);
}

TEST(Trainer, WritesCheckpointsAndLogs) {
    const auto train = fixtures::synthetic_pairs(4, 64, 0.4, 6);
    const auto val = fixtures::synthetic_pairs(2, 64, 0.4, 7);
    const fs::path dir = test::scratch_dir();
    TrainOptions o = fixtures::tiny_options("pointcn", dir);
    int calls = 0;
    const int threads_before = at::get_num_threads();
    o.threads = threads_before + 1;
    const TrainResult r = train_on(o, train, val, [&calls](const EpochRecord&) { ++calls; });
    EXPECT_EQ(calls, 2);
    EXPECT_EQ(at::get_num_threads(), threads_before);  // the caller's setting is restored
    ASSERT_TRUE(fs::exists(r.last));
    ASSERT_TRUE(fs::exists(r.best));
    const Checkpoint last = read_checkpoint(r.last);
    EXPECT_EQ(last.meta["model"], "pointcn");
    EXPECT_EQ(last.meta["epoch"], 2);
    EXPECT_FALSE(last.optimizer.empty());
    const Checkpoint best = read_checkpoint(r.best);
    EXPECT_EQ(best.meta["epoch"], r.best_epoch);
    EXPECT_TRUE(best.optimizer.empty());

    const std::string csv = trainer_test_read(dir / "log.csv");
    EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 3);  // header + 2 epochs
    EXPECT_THAT(csv, HasSubstr("epoch,learning_rate,loss,classification"));
    const auto log = nlohmann::json::parse(trainer_test_read(dir / "log.json"));
    EXPECT_EQ(log["options"]["model"], "pointcn");
    EXPECT_EQ(log["epochs"][1]["step_losses"].size(), 3u);
    // pointcn trains with BCE only: the other terms are not computed.
    EXPECT_TRUE(std::isnan(r.epochs[0].spectral_matching));
    EXPECT_FALSE(std::isnan(r.epochs[0].classification));
    for (const auto& e : fs::directory_iterator(dir)) {
        EXPECT_EQ(e.path().string().find(".tmp."), std::string::npos) << e.path();
    }
}

TEST(Trainer, LossWeightsSelectTheTrainedTerms) {
    const auto train = fixtures::synthetic_pairs(4, 64, 0.4, 8);
    const fs::path dir = test::scratch_dir();
    TrainOptions o = fixtures::tiny_options("pointdsc", dir / "sm_t");
    o.epochs = 1;
    o.steps_per_epoch = 1;
    o.losses.transformation = 1.0;  // BCE + SM + T
    const EpochRecord all = train_on(o, train, {}).epochs[0];
    EXPECT_FALSE(std::isnan(all.classification));
    EXPECT_FALSE(std::isnan(all.spectral_matching));
    EXPECT_FALSE(std::isnan(all.transformation));
    // The total is summed in float32.
    EXPECT_NEAR(all.loss, all.classification + all.spectral_matching + all.transformation, 1e-6);
    o.out = dir / "bce";
    o.losses.spectral_matching = 0;
    o.losses.transformation = 0;  // BCE only
    const EpochRecord bce = train_on(o, train, {}).epochs[0];
    EXPECT_TRUE(std::isnan(bce.spectral_matching));
    EXPECT_TRUE(std::isnan(bce.transformation));
    EXPECT_DOUBLE_EQ(bce.loss, bce.classification);
}

TEST(Trainer, BadInputGivesClearErrors) {
    const fs::path dir = test::scratch_dir();
    TrainOptions o = fixtures::tiny_options("pointcn", dir / "run");
    o.dataset = dir / "no-such-dataset";
    try {
        train(o);
        FAIL() << "no error";
    } catch (const IoError& e) {
        EXPECT_THAT(e.what(), HasSubstr("no-such-dataset"));
    }
    o.model = "pointnet";
    try {
        train(o);
        FAIL() << "no error";
    } catch (const InvalidArgument& e) {
        EXPECT_THAT(e.what(), HasSubstr("unknown backbone (known: 3dregnet, dgr, pointcn, pointdsc"));
    }
    o = fixtures::tiny_options("pointcn", dir / "run2");
    auto pairs = fixtures::synthetic_pairs(2, 32, 0.5, 9);
    pairs[1].scene = "7-scenes-redkitchen";
    try {
        train_on(o, pairs, {});
        FAIL() << "no error";
    } catch (const InvalidArgument& e) {
        EXPECT_THAT(e.what(), HasSubstr("7-scenes-redkitchen"));
        EXPECT_THAT(e.what(), HasSubstr("test scene"));
    }
    EXPECT_THROW(train_on(o, {}, {}), InvalidArgument);
    o.optimizer = "lbfgs";
    EXPECT_THROW(o.validate(), InvalidArgument);
    o = fixtures::tiny_options("pointcn", dir / "run3");
    EXPECT_FALSE(o.to_json().contains("min_inlier_ratio"));  // the default logs as before
    o.min_inlier_ratio = 0.3;
    EXPECT_EQ(o.to_json()["min_inlier_ratio"], 0.3);
    o.min_inlier_ratio = 1.0;
    try {
        o.validate();
        FAIL() << "no error";
    } catch (const InvalidArgument& e) {
        EXPECT_THAT(e.what(), HasSubstr("min_inlier_ratio"));
    }
}

TEST(Trainer, ModelDefaultsFollowTheSpec) {
    const TrainOptions dsc = TrainOptions::for_model("pointdsc");
    EXPECT_EQ(dsc.optimizer, "adam");
    EXPECT_EQ(dsc.learning_rate, 1e-4);
    EXPECT_EQ(dsc.weight_decay, 1e-6);
    EXPECT_EQ(dsc.lr_decay, 0.99);
    EXPECT_EQ(dsc.batch_size, 16u);
    EXPECT_EQ(dsc.num_correspondences, 1000u);
    TrainOptions sgd;
    sgd.set_optimizer("sgd");
    EXPECT_EQ(sgd.learning_rate, 0.1);
    EXPECT_EQ(sgd.momentum, 0.8);
    EXPECT_EQ(sgd.weight_decay, 1e-4);
    // DGR: the reference's SGD, and a whole FPFH set per pair (its features depend on density).
    const TrainOptions dgr = TrainOptions::for_model("dgr");
    EXPECT_EQ(dgr.optimizer, "sgd");
    EXPECT_EQ(dgr.learning_rate, 0.1);
    EXPECT_EQ(dgr.num_correspondences, 10000u);
    EXPECT_EQ(dgr.val_correspondences, 0u);
    EXPECT_EQ(TrainOptions::for_model("pointcn").num_correspondences, 1000u);
    EXPECT_EQ(TrainOptions::for_model("pointcn").val_correspondences, 1000u);
}

}  // namespace
}  // namespace gmf::training
