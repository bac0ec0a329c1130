// SPDX-License-Identifier: MIT
// `gmf experiment` end to end on a small fragment dataset with views: tiny W and Wo models
// trained here, then generalization, lighting and noise; losses and ablation training their
// missing models with --train; timing. Each checks its table's shape, the metric ranges, the JSON
// rows and the self-contained HTML.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdlib>
#include <nlohmann/json.hpp>
#include <string>

#include "evaluation/browser_check.hpp"
#include "gmf/io/atomic_file.hpp"
#include "gmf/io/image.hpp"
#include "test_data.hpp"
#include "training/training_fixtures.hpp"

namespace gmf::training {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::Not;

test::CliRun experiment_cli_run(const std::string& verb, const std::string& args) {
    return test::run_gmf(verb, args);
}

// Every row of the experiment's JSON scores `pairs` pairs, with metrics in [0, 100].
void experiment_expect_rows(const fs::path& json, std::size_t rows, std::size_t pairs = 1) {
    const auto j = nlohmann::json::parse(io::read_file(json));
    ASSERT_EQ(j["rows"].size(), rows) << json;
    for (const auto& r : j["rows"]) {
        EXPECT_EQ(r["pairs"], pairs) << r["label"];
        for (const char* k : {"RR", "IP", "IR", "F1"}) {
            EXPECT_GE(r[k].get<double>(), 0.0) << r["label"] << " " << k;
            EXPECT_LE(r[k].get<double>(), 100.0) << r["label"] << " " << k;
        }
        EXPECT_EQ(r["per_pair"].size(), pairs) << r["label"];
    }
}

TEST(ExperimentCli, GeneralizationLightingAndNoiseWriteTheirTablesAndReports) {
    const fs::path dir = test::scratch_dir();
    const fs::path data = dir / "data", models = dir / "models";
    fixtures::write_fragment_dataset(data, {"train", "test"});
    fixtures::write_fragment_views(data, {"train", "test"});
    fs::create_directories(models);
    const std::string train = "--model pointcn --dataset " + data.string() +
                              " --val-split '' --layers 1 --channels 8 --batch-size 1 "
                              "--correspondences 64 --threads 1 --quiet --epochs 1";
    for (const char* gmf : {"off", "on"}) {
        const fs::path run = dir / (std::string("run-") + gmf);
        const test::CliRun t =
            experiment_cli_run("train", train + " --gmf " + gmf + " --out " + run.string());
        ASSERT_EQ(t.code, 0) << t.out;
        fs::copy_file(run / "last.pt",
                      models / (std::string("pointcn") + (gmf == std::string("on") ? "+gmf" : "") + ".pt"));
    }

    const std::string common = " --data " + data.string() + " --models " + models.string() +
                               " --out " + (dir / "out").string() +
                               " --ransac-iterations 1000 --threads 1 --quiet";
    const test::CliRun g = experiment_cli_run("experiment", "generalization" + common);
    ASSERT_EQ(g.code, 0) << g.out;
    EXPECT_THAT(g.out, HasSubstr("| ransac-1k / 3DMatch | 1 |"));
    EXPECT_THAT(g.out, HasSubstr("| pointcn / 3DMatch | 1 |"));
    EXPECT_THAT(g.out, HasSubstr("| pointcn+gmf / 3DMatch | 1 |"));
    EXPECT_THAT(g.out, HasSubstr("| W − Wo | ΔRR |"));
    EXPECT_THAT(g.out, HasSubstr("dgr: no dgr in"));
    experiment_expect_rows(dir / "out" / "generalization.json", 3);
    const std::string html = io::read_file(dir / "out" / "generalization.html");
    EXPECT_THAT(html, HasSubstr("<svg"));
    EXPECT_THAT(html, HasSubstr("pointcn+gmf"));
    EXPECT_THAT(html, Not(HasSubstr("http://")));
    EXPECT_THAT(html, Not(HasSubstr("https://")));
    EXPECT_EQ(io::read_file(dir / "out" / "generalization.md").rfind("# generalization", 0), 0u);
    // The pair rendering: a 3-D PNG (the fixture has no intrinsics, so no 2-D one), embedded.
    const ColorImage render = io::read_color_image(dir / "out" / "generalization_pair_3d.png");
    EXPECT_EQ(render.width, 960);
    EXPECT_FALSE(fs::exists(dir / "out" / "generalization_pair_2d.png"));
    EXPECT_THAT(html, HasSubstr("data:image/png;base64,"));
    EXPECT_THAT(html, HasSubstr("inliers by the ground truth"));
    // Each learned row's weights: the pair's inlier probabilities, drawn and averaged per class.
    EXPECT_THAT(html, HasSubstr("pointcn+gmf: mean weight of inliers"));
    // The 3-D view: the ground truth and each method that returned a transform.
    EXPECT_THAT(html, HasSubstr("data-pose=\"1\""));
    if (const std::string chromium = test::find_chromium(); !chromium.empty()) {
        // 3-D ground truth, 3 x (weights, alignment), the ground-truth alignment.
        test::expect_report_renders(
            test::open_in_browser(chromium, dir / "out" / "generalization.html", dir / "browser"),
            8, 1);
    }

    // --max-correspondences samples every row's set (RANSAC's too) and is said above the table.
    {
        const auto all = nlohmann::json::parse(io::read_file(dir / "out" / "generalization.json"));
        const std::size_t n = all["rows"][0]["per_pair"][0]["num_correspondences"].get<std::size_t>();
        ASSERT_GT(n, 40u);
        EXPECT_EQ(all["settings"]["max_correspondences"], 0);
        const test::CliRun s = experiment_cli_run(
            "experiment", "generalization --data " + data.string() + " --models " + models.string() +
                              " --out " + (dir / "sampled").string() +
                              " --max-correspondences 40 --regnet-solver svd"
                              " --ransac-iterations 1000 --threads 1 --quiet");
        ASSERT_EQ(s.code, 0) << s.out;
        EXPECT_THAT(s.out, HasSubstr("sampled to 40."));
        EXPECT_THAT(s.out, HasSubstr("3dregnet uses its svd solver."));
        const auto j = nlohmann::json::parse(io::read_file(dir / "sampled" / "generalization.json"));
        EXPECT_EQ(j["settings"]["max_correspondences"], 40);
        EXPECT_EQ(j["settings"]["regnet_solver"], "svd");
        for (const auto& r : j["rows"]) EXPECT_EQ(r["per_pair"][0]["num_correspondences"], 40) << r["label"];
    }

    const test::CliRun l = experiment_cli_run("experiment", "lighting" + common);
    ASSERT_EQ(l.code, 0) << l.out;
    EXPECT_THAT(l.out, HasSubstr("| pointcn+gmf [even:0.3-1.8] / 3DMatch | 1 |"));
    EXPECT_THAT(l.out, HasSubstr("| pointcn+gmf [uneven:0.9-1.1] / 3DMatch | 1 |"));
    experiment_expect_rows(dir / "out" / "lighting.json", 9);

    const test::CliRun n = experiment_cli_run("experiment", "noise" + common);
    ASSERT_EQ(n.code, 0) << n.out;
    experiment_expect_rows(dir / "out" / "noise.json", 4);

    // No model pair: a clear error naming the folder.
    fs::create_directories(dir / "empty");
    const test::CliRun e = experiment_cli_run(
        "experiment", "generalization --data " + data.string() + " --models " +
                          (dir / "empty").string() + " --out " + (dir / "o2").string() + " --quiet");
    EXPECT_EQ(e.code, 2);
    EXPECT_THAT(e.out, HasSubstr("no backbone has both"));
}

// A study whose models are missing trains them with --train (into OUT/models/<name>/), and a
// second run reuses them; without --train the error names what is missing.
TEST(ExperimentCli, LossesAndAblationTrainTheirModels) {
    const fs::path dir = test::scratch_dir();
    const fs::path data = dir / "data", out = dir / "out";
    fixtures::write_fragment_dataset(data, {"train", "val", "test"});
    fixtures::write_fragment_views(data, {"train", "val", "test"});
    // The concatenation baselines project the end points.
    fixtures::write_fragment_intrinsics(data, {"train", "val", "test"});
    fs::create_directories(dir / "none");
    const std::string common = " --data " + data.string() + " --models " + (dir / "none").string() +
                               " --out " + out.string() +
                               " --ransac-iterations 1000 --threads 1 --quiet";
    const std::string budget = " --train --train-epochs 1 --train-steps 1 --train-batch 1 "
                               "--train-correspondences 64 --train-layers 1 --train-channels 8";
    // The loss study needs the similarity matrix of PointDSC (SM); the ablation runs on pointcn.
    const std::string losses_args = "losses" + common + " --study-backbone pointdsc";
    const test::CliRun missing = experiment_cli_run("experiment", losses_args);
    EXPECT_EQ(missing.code, 2);
    EXPECT_THAT(missing.out, HasSubstr("no model pointdsc-bce, pointdsc+gmf-bce"));
    EXPECT_THAT(missing.out, HasSubstr("--train"));

    const test::CliRun losses = experiment_cli_run("experiment", losses_args + budget);
    ASSERT_EQ(losses.code, 0) << losses.out;
    EXPECT_THAT(losses.out, HasSubstr("| pointdsc [BCE] / 3DMatch | 1 |"));
    EXPECT_THAT(losses.out, HasSubstr("| pointdsc+gmf [BCE+T] / 3DMatch | 1 |"));
    EXPECT_THAT(losses.out, HasSubstr("| pointdsc [BCE+SM] / 3DMatch |"));
    experiment_expect_rows(out / "losses.json", 7);  // RANSAC + 3 losses × W/Wo
    for (const char* m : {"pointdsc-bce", "pointdsc+gmf-bce", "pointdsc-bce+t", "pointdsc+gmf-bce+sm"}) {
        EXPECT_TRUE(fs::exists(out / "models" / m / "best.pt")) << m;
    }
    // Each variant trained with its own loss weights (PointDSC's default is BCE + SM).
    const auto weights = [&](const char* m) {
        return nlohmann::json::parse(io::read_file(out / "models" / m / "log.json"))["options"]["losses"];
    };
    EXPECT_EQ(weights("pointdsc-bce")["spectral_matching"].get<double>(), 0.0);
    EXPECT_EQ(weights("pointdsc-bce")["transformation"].get<double>(), 0.0);
    EXPECT_EQ(weights("pointdsc-bce+sm")["spectral_matching"].get<double>(), 1.0);
    EXPECT_EQ(weights("pointdsc+gmf-bce+t")["transformation"].get<double>(), 1.0);
    EXPECT_EQ(weights("pointdsc+gmf-bce+t")["spectral_matching"].get<double>(), 0.0);

    // The ablation's variants start from the encoder GMF-PointDSC learned above, frozen, with the
    // inlier-ratio curriculum.
    const fs::path encoder = out / "models" / "pointdsc+gmf-bce" / "best.pt";
    const test::CliRun ablation = experiment_cli_run(
        "experiment", "ablation" + common + " --study-backbone pointcn" + budget +
                          " --train-image-encoder " + encoder.string() +
                          " --train-freeze-image-encoder --train-min-inlier-ratio 0.2 --train-lr 3e-4");
    ASSERT_EQ(ablation.code, 0) << ablation.out;
    EXPECT_THAT(ablation.out, HasSubstr("| pointcn none (plain pointcn) / 3DMatch | 1 |"));
    EXPECT_THAT(ablation.out, HasSubstr("| pointcn w/o Fusion-1 / 3DMatch | 1 |"));
    EXPECT_THAT(ablation.out, HasSubstr("| pointcn w/o LCPE / 3DMatch | 1 |"));
    EXPECT_THAT(ablation.out, HasSubstr("| pointcn full GMF / 3DMatch | 1 |"));
    EXPECT_THAT(ablation.out, HasSubstr("| pointcn [xyz rgb] concatenation / 3DMatch | 1 |"));
    EXPECT_THAT(ablation.out, HasSubstr("| pointcn texture-feature concatenation / 3DMatch | 1 |"));
    EXPECT_THAT(ablation.out, HasSubstr("| pointcn GMF, LCPE in Morton order / 3DMatch | 1 |"));
    EXPECT_THAT(ablation.out, HasSubstr("| pointcn GMF + pixel encoding / 3DMatch | 1 |"));
    experiment_expect_rows(out / "ablation.json", 8);
    // The rgb baseline's first layer reads 12 inputs: 6 coordinates and 6 colours.
    {
        const auto ck = nlohmann::json::parse(io::read_file(out / "models" / "pointcn-concat-rgb" / "log.json"));
        EXPECT_EQ(ck["options"]["texture_concat"], "rgb");
        EXPECT_FALSE(ck["options"].contains("freeze_image_encoder"));  // it has no encoder
        EXPECT_EQ(ck["options"]["min_inlier_ratio"].get<double>(), 0.2);
        EXPECT_EQ(ck["options"]["learning_rate"].get<double>(), 3e-4);
    }
    for (const char* m : {"pointcn+gmf-no-lcpe", "pointcn-concat-features"}) {
        const auto ck = nlohmann::json::parse(io::read_file(out / "models" / m / "log.json"));
        EXPECT_TRUE(ck["options"]["freeze_image_encoder"].get<bool>()) << m;
        EXPECT_EQ(ck["options"]["image_encoder_weights"].get<std::string>(), encoder.string()) << m;
    }
    EXPECT_THAT(io::read_file(out / "ablation.html"), HasSubstr("<svg"));
    // A second run finds the models it trained and trains nothing.
    const auto mtime = fs::last_write_time(out / "models" / "pointcn+gmf-no-lcpe" / "best.pt");
    const test::CliRun again = experiment_cli_run("experiment", "ablation" + common + " --study-backbone pointcn");
    ASSERT_EQ(again.code, 0) << again.out;
    EXPECT_EQ(fs::last_write_time(out / "models" / "pointcn+gmf-no-lcpe" / "best.pt"), mtime);

    // A run with fewer epochs than --train-epochs (an interrupted one has its best.pt already) is
    // continued from last.pt, not scored as it stands.
    const auto epochs_of = [&](const char* m) {
        return nlohmann::json::parse(io::read_file(out / "models" / m / "log.json"))["epochs"].size();
    };
    std::string longer = budget;
    longer.replace(longer.find("--train-epochs 1"), 16, "--train-epochs 2");
    const test::CliRun more = experiment_cli_run(
        "experiment", "ablation" + common + " --study-backbone pointcn" + longer +
                          " --train-image-encoder " + encoder.string() +
                          " --train-freeze-image-encoder --train-min-inlier-ratio 0.2 --train-lr 3e-4");
    ASSERT_EQ(more.code, 0) << more.out;
    EXPECT_EQ(epochs_of("pointcn+gmf-no-lcpe"), 2u);
    EXPECT_EQ(epochs_of("pointcn-concat-rgb"), 2u);
    // Without --train, a run that stopped early is still used, with a line that says so.
    {
        const fs::path log = out / "models" / "pointcn+gmf-no-lcpe" / "log.json";
        auto j = nlohmann::json::parse(io::read_file(log));
        j["options"]["epochs"] = 5;
        io::write_file_atomic(log, j.dump());
    }
    const test::CliRun stopped = experiment_cli_run("experiment", "ablation" + common + " --study-backbone pointcn");
    ASSERT_EQ(stopped.code, 0) << stopped.out;
    EXPECT_THAT(stopped.out, HasSubstr("pointcn+gmf-no-lcpe/best.pt: its run stopped after epoch 2 of 5"));
}

// The real redkitchen pairs end to end (issue 5 item 6): scripts/real-benchmark lays them out,
// `gmf prepare 3dmatch|3dlomatch` caches their correspondences, and `gmf experiment
// generalization` scores the shipped PointDSC W and Wo on them with a report. 0–6 and 0–7 have
// their reference frames as images; the other pairs (21–34 among them) go through the
// texture-missing mode's rendered views. Evaluation only: 7-scenes-redkitchen is a test scene.
TEST(ExperimentCli, RealRedkitchenPrepareEvaluateReport) {
    const fs::path real = test::real_data("");
    GMF_REQUIRE_DATA(real / "3dmatch_fragments_redkitchen" / "benchmarks");
    const fs::path dir = test::scratch_dir();
    const std::string script = std::string(GMF_SOURCE_DIR) + "/scripts/real-benchmark";
    ASSERT_EQ(std::system((script + " " + (dir / "real").string() + " " + real.string() +
                           " 2>/dev/null").c_str()),
              0);
    struct Bench {
        const char* dataset;
        const char* benchmark;
        std::size_t pairs, with_images;
    };
    for (const Bench b : {Bench{"3dmatch", "3DMatch", 6, 2}, Bench{"3dlomatch", "3DLoMatch", 8, 1}}) {
        const fs::path cache = dir / (std::string("cache-") + b.dataset);
        const test::CliRun prep = test::run_gmf(
            "prepare", std::string(b.dataset) + " --root " + (dir / "real").string() + " --out " +
                           cache.string());
        ASSERT_EQ(prep.code, 0) << prep.out;
        EXPECT_THAT(prep.out, HasSubstr("| test | " + std::string(b.benchmark) + " | " +
                                        std::to_string(b.pairs) + " | 0 |"));
        EXPECT_THAT(prep.out, HasSubstr(" | " + std::to_string(b.with_images) + " |\n"));
        const fs::path out = dir / (std::string("out-") + b.dataset);
        const test::CliRun gen = experiment_cli_run(
            "experiment", "generalization --data " + cache.string() + " --out " + out.string() +
                              " --backbones pointdsc --texture-missing render "
                              "--ransac-iterations 1000 --threads 1 --quiet");
        ASSERT_EQ(gen.code, 0) << gen.out;
        ASSERT_NO_FATAL_FAILURE(experiment_expect_rows(out / "generalization.json", 3, b.pairs));  // RANSAC, Wo, W
        const auto j = nlohmann::json::parse(io::read_file(out / "generalization.json"));
        // The six 3DMatch pairs overlap well: RANSAC-1k registers at least 4 of them (5 measured),
        // the shipped GMF-PointDSC at least as many (6).
        if (std::string(b.benchmark) == "3DMatch") {
            EXPECT_GE(j["rows"][0]["RR"].get<double>(), 66.0);
            EXPECT_GE(j["rows"][2]["RR"].get<double>(), 66.0);
        }
        const std::string html = io::read_file(out / "generalization.html");
        EXPECT_THAT(html, HasSubstr("<svg"));
        EXPECT_THAT(html, HasSubstr("data:image/png;base64,"));
        if (const std::string chromium = test::find_chromium(); !chromium.empty()) {
            // The ground truth in 3-D (and over the photos when the pair has them), RANSAC, Wo
            // and W by weight and by alignment, the ground-truth alignment.
            test::expect_report_renders(
                test::open_in_browser(chromium, out / "generalization.html", out / "browser"), 8, 1);
        }
    }
}

TEST(ExperimentCli, TimingWritesTheComponentTable) {
    const fs::path dir = test::scratch_dir();
    const fs::path data = dir / "data", out = dir / "out";
    fixtures::write_fragment_dataset(data, {"test"});
    fixtures::write_fragment_views(data, {"test"});
    const test::CliRun t = experiment_cli_run(
        "experiment", "timing --data " + data.string() + " --out " + out.string() +
                          " --timing-sizes 64 200 --timing-repetitions 1 --threads 1 --quiet");
    ASSERT_EQ(t.code, 0) << t.out;
    EXPECT_THAT(t.out, HasSubstr("| one Fusion-2 (LCPE included) | 64 |"));
    EXPECT_THAT(t.out, HasSubstr("| Fusion-1 (300 × 300 tokens) | 200 |"));
    EXPECT_THAT(t.out, HasSubstr("| **GMF overhead** | 200 |"));
    const auto j = nlohmann::json::parse(io::read_file(out / "timing.json"));
    ASSERT_EQ(j["rows"].size(), 16u);  // 8 components × 2 sizes
    for (const auto& r : j["rows"]) {
        EXPECT_GT(r["ms"].get<double>(), 0.0) << r["component"];
        EXPECT_GT(r["share"].get<double>(), 0.0) << r["component"];
    }
    // The GMF forward contains the plain network's work and more.
    EXPECT_GT(j["overhead_percent"][1].get<double>(), 0.0);
    EXPECT_THAT(io::read_file(out / "timing.html"), HasSubstr("<svg"));
}

}  // namespace
}  // namespace gmf::training
