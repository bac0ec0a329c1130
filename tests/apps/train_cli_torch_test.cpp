// SPDX-License-Identifier: MIT
// `gmf train` end to end on a two-scene fragment dataset, and its errors.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "gmf/io/correspondence_file.hpp"
#include "gmf/io/image.hpp"
#include "gmf/pipeline/learned_estimator.hpp"
#include "test_data.hpp"
#include "training/training_fixtures.hpp"

namespace gmf::training {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

using TrainCliRun = test::CliRun;

TrainCliRun gmf_cli_run(const std::string& verb, const std::string& args) {
    return test::run_gmf(verb, args);
}

TrainCliRun train_cli_run(const std::string& args) { return gmf_cli_run("train", args); }

TEST(TrainCli, TrainsWritesTheRunAndReportsBadInput) {
    const fs::path dir = test::scratch_dir();
    fixtures::write_fragment_dataset(dir / "data", {"train", "val"});
    const std::string common = " --dataset " + (dir / "data").string() +
                               " --layers 1 --channels 8 --batch-size 1 --correspondences 64 "
                               "--val-correspondences 64 --threads 1 --quiet";
    const TrainCliRun ok = train_cli_run("--model pointcn --out " + (dir / "run").string() +
                                         common + " --epochs 2");
    ASSERT_EQ(ok.code, 0) << ok.out;
    const auto j = nlohmann::json::parse(ok.out);
    EXPECT_EQ(j["model"], "pointcn");
    EXPECT_EQ(j["epochs"], 2);
    EXPECT_EQ(j["train_pairs"], 1);
    EXPECT_EQ(j["val_pairs"], 1);
    for (const char* f : {"best.pt", "last.pt", "log.csv", "log.json"}) {
        EXPECT_TRUE(fs::exists(dir / "run" / f)) << f;
    }
    // What a kill -9 during a checkpoint write leaves (issue 21 item 6): the resumed run removes
    // it; a temporary of a live process (this one) stays.
    const pid_t child = ::fork();
    if (child == 0) ::_exit(0);
    ::waitpid(child, nullptr, 0);
    const fs::path stale = dir / "run" / ("last.pt.tmp." + std::to_string(child));
    const fs::path live = dir / "run" / ("best.pt.tmp." + std::to_string(::getpid()));
    std::ofstream(stale) << "half a checkpoint";
    std::ofstream(live) << "being written";
    const TrainCliRun resumed = train_cli_run("--model pointcn --out " + (dir / "run").string() +
                                              common + " --epochs 3 --resume");
    ASSERT_EQ(resumed.code, 0) << resumed.out;
    EXPECT_FALSE(fs::exists(stale));
    EXPECT_TRUE(fs::exists(live));
    // Bad input is one line on stderr and exit code 2 (the library cases: trainer_test.cpp).
    const TrainCliRun data = train_cli_run("--model pointcn --out " + (dir / "r2").string() +
                                           " --dataset " + (dir / "missing").string());
    EXPECT_EQ(data.code, 2);
    EXPECT_THAT(data.out, HasSubstr("gmf: error:"));
    EXPECT_THAT(data.out, HasSubstr("missing: no such dataset folder"));
}

// --hard-negative-weight (training/hard_negatives.hpp): recorded in the run's options only when on,
// counted per epoch, checked on --resume, and refused when negative.
TEST(TrainCli, HardNegativeWeightIsRecordedCountedAndCheckedOnResume) {
    const fs::path dir = test::scratch_dir();
    fixtures::write_fragment_dataset(dir / "data", {"train", "val"});
    const std::string common = " --model pointcn --out " + (dir / "run").string() + " --dataset " +
                               (dir / "data").string() +
                               " --layers 1 --channels 8 --batch-size 2 --correspondences 64 "
                               "--val-correspondences 64 --threads 1 --quiet";
    const TrainCliRun ok = train_cli_run(common + " --epochs 1 --hard-negative-weight 4");
    ASSERT_EQ(ok.code, 0) << ok.out;
    std::ifstream f(dir / "run" / "log.json");
    const auto log = nlohmann::json::parse(f);
    EXPECT_EQ(log["options"]["hard_negative_weight"], 4.0);
    ASSERT_EQ(log["epochs"].size(), 1u);
    EXPECT_TRUE(log["epochs"][0]["hard_negative_sets"].is_number_unsigned());
    // Validation records the hard AUC beside the weight AUC (null where no pair has one).
    EXPECT_TRUE(log["epochs"][0].contains("val_hard_AUC"));
    EXPECT_TRUE(log["epochs"][0]["val_outvoted"].is_number_unsigned());
    EXPECT_LE(log["epochs"][0]["hard_negative_sets"].get<std::size_t>(),
              2 * log["epochs"][0]["steps"].get<std::size_t>());
    const TrainCliRun other = train_cli_run(common + " --epochs 2 --resume");
    EXPECT_EQ(other.code, 2);
    EXPECT_THAT(other.out, HasSubstr("--resume: option 'hard_negative_weight'"));
    const TrainCliRun same = train_cli_run(common + " --epochs 2 --resume --hard-negative-weight 4");
    EXPECT_EQ(same.code, 0) << same.out;
    const TrainCliRun bad = train_cli_run(" --model pointcn --out " + (dir / "r2").string() +
                                          " --dataset " + (dir / "data").string() +
                                          " --hard-negative-weight -1 --quiet");
    EXPECT_EQ(bad.code, 2);
    EXPECT_THAT(bad.out, HasSubstr("hard_negative"));
}

// The trained checkpoint drives `gmf evaluate --model` and `gmf register --method` (issue 3 item 6):
// the command's transform is the library's on the same correspondences, and misuse is one line.
TEST(TrainCli, EvaluateAndRegisterUseTheTrainedWeights) {
    const fs::path dir = test::scratch_dir();
    fixtures::write_fragment_dataset(dir / "data", {"train", "val"});
    const TrainCliRun trained = train_cli_run(
        "--model pointcn --out " + (dir / "run").string() + " --dataset " +
        (dir / "data").string() +
        " --layers 1 --channels 8 --batch-size 1 --correspondences 64 --val-correspondences 64 "
        "--threads 1 --quiet --epochs 1");
    ASSERT_EQ(trained.code, 0) << trained.out;
    const std::string weights = (dir / "run" / "best.pt").string();

    const TrainCliRun eval = gmf_cli_run(
        "evaluate", "--dataset " + (dir / "data").string() + " --split val --model pointcn" +
                        " --weights " + weights + " --quiet --json " +
                        (dir / "eval.json").string());
    ASSERT_EQ(eval.code, 0) << eval.out;
    EXPECT_THAT(eval.out, HasSubstr("| pointcn / 3DMatch"));
    std::ifstream in(dir / "eval.json");
    const auto ej = nlohmann::json::parse(in);
    EXPECT_EQ(ej["method"], "pointcn");
    EXPECT_EQ(ej["pairs"], 1);
    EXPECT_GE(ej["RR"].get<double>(), 0.0);
    EXPECT_LE(ej["RR"].get<double>(), 100.0);
    EXPECT_GT(ej["mean_correspondences"].get<double>(), 0.0);

    // register on a correspondence file = make_learned_estimator on the same set, to 1e-6.
    const auto pairs = fixtures::synthetic_pairs(1, 120, 0.5, 31);
    const fs::path corr = dir / "corr.txt";
    io::write_correspondences(corr, pairs[0].correspondences);
    const Correspondences read = io::read_correspondences(corr);
    pipeline::LearnedEstimatorOptions lo;
    lo.model = "pointcn";
    lo.weights = weights;
    lo.threads = 1;
    const auto expected = pipeline::make_learned_estimator(lo)(read);
    // --corr replaces matching; the clouds are still read (and must be valid), so any small one.
    const fs::path ply = dir / "p.ply";
    {
        std::ofstream f(ply);
        f << "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
             "property float z\nend_header\n0 0 0\n1 0 0\n0 1 0\n";
    }
    const test::RegisterRun r = test::run_register(ply.string() + " " + ply.string() + " --corr " +
                                                   corr.string() + " --method pointcn --weights " +
                                                   weights);
    if (expected.valid) {
        ASSERT_EQ(r.code, 0) << r.out;
        const auto rj = nlohmann::json::parse(r.json);
        for (int row = 0; row < 4; ++row) {
            for (int col = 0; col < 4; ++col) {
                EXPECT_NEAR(rj["transform"][row][col].get<double>(),
                            expected.T_tgt_src(row, col), 1e-6);
            }
        }
        EXPECT_EQ(rj["inliers"].size(), expected.num_inliers);
        EXPECT_EQ(rj["num_inliers"].get<std::size_t>(), expected.num_inliers);
        EXPECT_EQ(rj["weights"], weights);
        EXPECT_EQ(rj["weights_file_sha256"].get<std::string>().size(), 64u);
        EXPECT_FALSE(rj["gmf"].get<bool>());
        // Stdout is one line for a person, no JSON.
        EXPECT_THAT(r.out, HasSubstr("pointcn [" + fs::path(weights).filename().string()));
        EXPECT_THAT(r.out, HasSubstr(" correspondences, "));
        EXPECT_EQ(r.out.find('{'), std::string::npos) << r.out;
    } else {
        EXPECT_EQ(r.code, 1) << r.out;
    }

    // No --weights and no such model shipped with gmf (models/ ships no 3dregnet).
    const TrainCliRun no_weights =
        gmf_cli_run("register", ply.string() + " " + ply.string() + " --method 3dregnet");
    EXPECT_EQ(no_weights.code, 2);
    EXPECT_THAT(no_weights.out, HasSubstr("no model of this kind ships with gmf"));
    EXPECT_THAT(no_weights.out, HasSubstr("give its weights with --weights"));
    const TrainCliRun classical = gmf_cli_run(
        "register", ply.string() + " " + ply.string() + " --method ransac --weights " + weights);
    EXPECT_EQ(classical.code, 2);
    EXPECT_THAT(classical.out, HasSubstr("is classical and takes no weights"));
    const TrainCliRun missing = gmf_cli_run(
        "evaluate", "--dataset " + (dir / "data").string() +
                        " --split val --model pointcn --weights " + (dir / "nope.pt").string());
    EXPECT_EQ(missing.code, 2);
    EXPECT_THAT(missing.out, HasSubstr("nope.pt"));
}

// GMF from the command line (issue 4 item 3): `gmf train --gmf on` on a dataset with views,
// `gmf evaluate` reads them (and perturbs one for the robustness study), and the everyday
// `gmf register SRC TGT --src-image A --tgt-image B --method NAME --weights CKPT`.
TEST(TrainCli, GMFTrainsEvaluatesAndRegistersWithTheViews) {
    const fs::path dir = test::scratch_dir();
    fixtures::write_fragment_dataset(dir / "data", {"train", "val"});
    fixtures::write_fragment_views(dir / "data", {"train", "val"});
    const TrainCliRun trained = train_cli_run(
        "--model pointcn --gmf on --out " + (dir / "run").string() + " --dataset " +
        (dir / "data").string() +
        " --layers 1 --channels 8 --batch-size 1 --correspondences 64 --val-correspondences 64 "
        "--threads 1 --quiet --epochs 1");
    ASSERT_EQ(trained.code, 0) << trained.out;
    const std::string weights = (dir / "run" / "best.pt").string();

    const std::string val = "--dataset " + (dir / "data").string() + " --split val --model pointcn" +
                            " --weights " + weights + " --quiet";
    const TrainCliRun eval = gmf_cli_run("evaluate", val);
    ASSERT_EQ(eval.code, 0) << eval.out;
    EXPECT_THAT(eval.out, HasSubstr("| pointcn+gmf / 3DMatch"));
    const TrainCliRun dark = gmf_cli_run("evaluate", val + " --perturb-image even:0.5-0.9");
    ASSERT_EQ(dark.code, 0) << dark.out;
    EXPECT_THAT(dark.out, HasSubstr("| pointcn+gmf [tgt even:0.5-0.9] / 3DMatch"));
    const TrainCliRun plain = gmf_cli_run("evaluate", val + " --gmf off");
    EXPECT_EQ(plain.code, 2);
    EXPECT_THAT(plain.out, HasSubstr("trained with GMF"));

    // register with views = the library's estimator with the same views, to 1e-6.
    const auto pairs = fixtures::synthetic_pairs(1, 120, 0.5, 32);
    const fs::path corr = dir / "corr.txt";
    io::write_correspondences(corr, pairs[0].correspondences);
    const fs::path frag = dir / "data" / "val" / "fragments" / "tiny-1";
    const std::string a = (frag / "cloud_bin_1.color.png").string();
    const std::string b = (frag / "cloud_bin_0.color.png").string();
    pipeline::LearnedEstimatorOptions lo;
    lo.model = "pointcn";
    lo.weights = weights;
    lo.threads = 1;
    PairViews views;
    views.src_image = io::read_color_image(a);
    views.tgt_image = io::read_color_image(b);
    const auto expected = pipeline::make_learned_estimator(lo)(io::read_correspondences(corr), views);
    const std::string cloud = (frag / "cloud_bin_0.ply").string();
    const std::string reg = cloud + " " + cloud + " --corr " + corr.string() +
                            " --method pointcn --weights " + weights;
    const test::RegisterRun r = test::run_register(reg + " --src-image " + a + " --tgt-image " + b);
    if (expected.valid) {
        ASSERT_EQ(r.code, 0) << r.out;
        const auto rj = nlohmann::json::parse(r.json);
        EXPECT_TRUE(rj["gmf"].get<bool>());
        EXPECT_THAT(r.out, HasSubstr("images fused"));
        for (int row = 0; row < 4; ++row) {
            for (int col = 0; col < 4; ++col) {
                EXPECT_NEAR(rj["transform"][row][col].get<double>(),
                            expected.T_tgt_src(row, col), 1e-6);
            }
        }
    } else {
        EXPECT_EQ(r.code, 1) << r.out;
    }
    const TrainCliRun blind = gmf_cli_run("register", reg);
    EXPECT_EQ(blind.code, 2);
    EXPECT_THAT(blind.out, HasSubstr("give --src-image and --tgt-image"));
    const TrainCliRun classical =
        gmf_cli_run("register", cloud + " " + cloud + " --method ransac --gmf on");
    EXPECT_EQ(classical.code, 2);
    EXPECT_THAT(classical.out, HasSubstr("fuses no images"));
}

}  // namespace
}  // namespace gmf::training
