// SPDX-License-Identifier: MIT
// The experiment report (experiments/report.hpp) on a generated RGB-D benchmark: two classical
// methods evaluated for real, composed into the three files, and the HTML opened in headless
// Chromium, which must show every image and the 3-D view without a script error. The same check
// catches a report with a broken image or a failing script.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "evaluation/browser_check.hpp"
#include "evaluation/markup_check.hpp"
#include "gmf/experiments/report.hpp"
#include "gmf/io/atomic_file.hpp"
#include "test_data.hpp"

namespace gmf::experiments {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

// RANSAC and SC²-PCR on the first pair of each benchmark of a small `gmf synth` scene, as rows of a
// report, with SC²-PCR vs RANSAC standing in for a W vs Wo comparison.
ExperimentReport synthetic_report(const fs::path& dir) {
    const test::CliRun synth = test::run_gmf(
        "synth", "--out " + (dir / "data").string() +
                     " --scenes 1 --fragments 5 --seed 7 --train-fraction 0 --val-fraction 0 "
                     "--threads 2 --quiet");
    EXPECT_EQ(synth.code, 0) << synth.out;
    ExperimentReport r;
    r.name = "classical";
    r.data = (dir / "data").string();
    r.intro = "RANSAC and SC²-PCR on a generated scene.";
    r.settings_json = {{"ransac_iterations", 2000}};
    for (const std::string bench : {"3DMatch", "3DLoMatch"}) {
        data::FragmentDatasetOptions fo;
        fo.benchmark = bench;
        fo.max_pairs = 2;
        fo.with_images_only = true;
        const data::FragmentDataset ds(dir / "data" / "test", fo);
        for (const std::string method : {"ransac", "sc2pcr"}) {
            pipeline::EvaluateOptions eo;
            eo.registration = pipeline::RegisterOptions::for_dataset("3DMatch");
            eo.registration.method = method;
            eo.registration.ransac.max_iterations = 2000;
            eo.progress = false;
            eo.detailed_pairs = 1;
            r.rows.push_back({method + " / " + bench, method, "", bench, pipeline::evaluate_dataset(ds, eo)});
        }
        r.comparisons.push_back({"sc2pcr vs ransac / " + bench, r.rows.back().result.summary,
                                 r.rows[r.rows.size() - 2].result.summary});
    }
    return r;
}

TEST(ExperimentReport, ComposesTheThreeFilesAndRendersInABrowser) {
    const fs::path dir = test::scratch_dir();
    const ExperimentReport r = synthetic_report(dir);
    ASSERT_EQ(r.rows.size(), 4u);
    ASSERT_EQ(r.rows[0].result.details.size(), 1u);
    const pipeline::PairDetail& d = r.rows[0].result.details[0];
    EXPECT_EQ(d.correspondences.size(), r.rows[0].result.pairs[0].num_correspondences);
    EXPECT_EQ(d.labels.size(), d.correspondences.size());
    EXPECT_EQ(d.estimate.T_tgt_src, r.rows[0].result.pairs[0].T_tgt_src);

    write_report(r, dir / "out");
    const std::string md = io::read_file(dir / "out" / "classical.md");
    EXPECT_EQ(md.rfind("# classical\n", 0), 0u);
    EXPECT_THAT(md, HasSubstr("| sc2pcr vs ransac / 3DMatch |"));
    const auto j = nlohmann::json::parse(io::read_file(dir / "out" / "classical.json"));
    ASSERT_EQ(j["rows"].size(), 4u);
    EXPECT_EQ(j["rows"][1]["per_pair"].size(), r.rows[1].result.pairs.size());
    EXPECT_EQ(j["settings"]["ransac_iterations"], 2000);

    const std::string html = io::read_file(dir / "out" / "classical.html");
    EXPECT_EQ(test::markup_problem(html), "");
    EXPECT_EQ(html.find("://"), std::string::npos);
    // The histograms: one per benchmark, on an axis that fits FPFH's few percent.
    EXPECT_THAT(html, HasSubstr("3DMatch: 2 pairs by their inlier ratio"));
    EXPECT_THAT(html, HasSubstr("3DLoMatch: 2 pairs by their inlier ratio"));
    EXPECT_THAT(html, HasSubstr("lower is better"));
    EXPECT_THAT(html, HasSubstr("ΔRE ↓ better"));
    // The pair: a legend, both pictures with what they draw, each method by weight and alignment.
    const std::size_t inliers = std::size_t(std::count(d.labels.begin(), d.labels.end(), 1));
    EXPECT_THAT(html, HasSubstr(" of " + std::to_string(inliers) + " inliers and "));
    EXPECT_THAT(html, HasSubstr("ransac: mean weight of inliers"));
    EXPECT_THAT(html, HasSubstr("sc2pcr: RE "));
    EXPECT_EQ(test::count_of(html, "<div class=\"gmf-viewer\" id="), 1u);
    EXPECT_EQ(test::count_of(html, "data-pose=\""), 3u);  // ground truth, ransac, sc2pcr
    EXPECT_TRUE(fs::exists(dir / "out" / "classical_pair_2d.png"));
    EXPECT_TRUE(fs::exists(dir / "out" / "classical_pair_3d.png"));

    const std::string chromium = test::find_chromium();
    if (chromium.empty()) GTEST_SKIP() << "no chromium installed (Debian: apt-get install chromium)";
    const test::BrowserCheck b = test::open_in_browser(chromium, dir / "out" / "classical.html",
                                                       dir / "browser");
    // 2 ground-truth pictures, 2 methods x (weights, alignment), the ground-truth alignment.
    test::expect_report_renders(b, 7, 1);
    EXPECT_EQ(b.page["images"].get<std::size_t>(), 7u);
}

// The same check fails on what it is there to catch: a script error, and an image that does not
// decode. Each problem also shows as a banner on the page.
TEST(ExperimentReport, BrowserCheckCatchesAScriptErrorAndABrokenImage) {
    const std::string chromium = test::find_chromium();
    if (chromium.empty()) GTEST_SKIP() << "no chromium installed (Debian: apt-get install chromium)";
    const fs::path dir = test::scratch_dir();
    evaluation::HtmlReport report("broken");
    report.section("Pictures");
    ColorImage img;
    img.width = img.height = 8;
    img.data.assign(8 * 8 * 3, 200);
    report.image(img, "fine");
    report.image(img, "to break");
    std::string html = report.html();
    const std::string png = "data:image/png;base64,";
    const auto second = html.find(png, html.find(png) + 1);
    ASSERT_NE(second, std::string::npos);
    html.replace(second + png.size(), 12, "AAAAAAAAAAAA");  // no PNG signature any more
    const auto end = html.find("</main>");
    html.insert(end, "<script>undefined_function();</script>\n");
    io::write_file_atomic(dir / "broken.html", html);

    const test::BrowserCheck b = test::open_in_browser(chromium, dir / "broken.html", dir / "b");
    ASSERT_EQ(b.failure, "");
    EXPECT_EQ(b.page["images"], 2);
    EXPECT_EQ(b.page["broken_images"], 1);
    ASSERT_EQ(b.page["errors"].size(), 2u) << b.page.dump();  // the script, the image
    EXPECT_THAT(b.page["errors"].dump(), HasSubstr("undefined_function"));
    EXPECT_THAT(b.console, HasSubstr("Uncaught ReferenceError"));
    const std::string dom = io::read_file(dir / "b" / "dom.html");
    EXPECT_THAT(dom, HasSubstr("This report has a problem"));
}

}  // namespace
}  // namespace gmf::experiments
