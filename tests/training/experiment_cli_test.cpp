// SPDX-License-Identifier: MIT
// `gmf experiment` end to end on a two-split fragment dataset with views: tiny W and Wo models
// trained here, then generalization, lighting and noise, checking each table's shape, the metric
// ranges, the JSON rows and the self-contained HTML.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>

#include "gmf/io/atomic_file.hpp"
#include "gmf/io/image.hpp"
#include "test_data.hpp"
#include "training_fixtures.hpp"

namespace gmf::training {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::Not;

test::CliRun experiment_cli_run(const std::string& verb, const std::string& args) {
    return test::run_gmf(verb, args);
}

void experiment_expect_rows(const fs::path& json, std::size_t rows) {
    const auto j = nlohmann::json::parse(io::read_file(json));
    ASSERT_EQ(j["rows"].size(), rows);
    for (const auto& r : j["rows"]) {
        EXPECT_EQ(r["pairs"], 1) << r["label"];
        for (const char* k : {"RR", "IP", "IR", "F1"}) {
            EXPECT_GE(r[k].get<double>(), 0.0) << r["label"] << " " << k;
            EXPECT_LE(r[k].get<double>(), 100.0) << r["label"] << " " << k;
        }
        EXPECT_EQ(r["per_pair"].size(), 1u);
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
    EXPECT_THAT(g.out, HasSubstr("dgr: dgr.pt missing"));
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
    EXPECT_THAT(html, HasSubstr("inliers (ground truth)"));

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

}  // namespace
}  // namespace gmf::training
