// SPDX-License-Identifier: MIT
#include "gmf/evaluation/html_report.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <nlohmann/json.hpp>

#include "evaluation/markup_check.hpp"
#include "gmf/core/error.hpp"
#include "gmf/core/transform.hpp"
#include "gmf/correspondence/labels.hpp"
#include "gmf/evaluation/correspondence_render.hpp"
#include "gmf/geometry/kdtree.hpp"
#include "gmf/io/atomic_file.hpp"
#include "gmf/io/image.hpp"
#include "gmf/io/point_cloud_io.hpp"
#include "gmf/io/rgbd.hpp"
#include "test_data.hpp"

using namespace gmf;
using namespace gmf::evaluation;
using gmf::test::count_of;
using gmf::test::markup_problem;

namespace {

// Every src="..." value in the document.
std::vector<std::string> src_values(const std::string& html) {
    std::vector<std::string> out;
    for (auto p = html.find("src=\""); p != std::string::npos; p = html.find("src=\"", p + 1)) {
        const auto e = html.find('"', p + 5);
        out.push_back(html.substr(p + 5, e - p - 5));
    }
    return out;
}

// The report must never make a browser fetch anything.
void expect_self_contained(const std::string& html) {
    EXPECT_EQ(html.find("http://"), std::string::npos);
    EXPECT_EQ(html.find("https://"), std::string::npos);
    EXPECT_EQ(html.find("<link"), std::string::npos);
    EXPECT_EQ(html.find("<script src"), std::string::npos);
    EXPECT_EQ(html.find("import("), std::string::npos);
    EXPECT_EQ(html.find("fetch("), std::string::npos);
    for (const auto& v : src_values(html)) {
        EXPECT_EQ(v.rfind("data:image/png;base64,", 0), 0u) << v.substr(0, 40);
    }
    for (auto p = html.find("href=\""); p != std::string::npos; p = html.find("href=\"", p + 1)) {
        EXPECT_EQ(html[p + 6], '#') << "href to something other than an anchor";
    }
    EXPECT_EQ(markup_problem(html), "");
}

ColorImage gradient(int w, int h) {
    ColorImage img;
    img.width = w;
    img.height = h;
    img.data.resize(std::size_t(w) * h * 3);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            std::uint8_t* p = img.at(x, y);
            p[0] = std::uint8_t(x * 255 / w);
            p[1] = std::uint8_t(y * 255 / h);
            p[2] = 128;
        }
    return img;
}

Summary summary(double rr, double f1, std::size_t successes) {
    Summary s;
    s.pairs = 100;
    s.successes = successes;
    s.rr = rr;
    s.scene_rr = rr;
    s.re_deg = 2.1;
    s.te_m = 0.065;
    s.f1 = f1;
    return s;
}

}  // namespace

TEST(HtmlReport, Base64RoundTrip) {
    EXPECT_EQ(base64_encode(""), "");
    EXPECT_EQ(base64_encode("f"), "Zg==");
    EXPECT_EQ(base64_encode("fo"), "Zm8=");
    EXPECT_EQ(base64_encode("foobar"), "Zm9vYmFy");
    std::string all;
    for (int k = 0; k < 256; ++k) all += char(k);
    for (std::size_t n = 0; n <= all.size(); n += 37) {
        EXPECT_EQ(base64_decode(base64_encode(all.substr(0, n))), all.substr(0, n));
    }
    EXPECT_THROW(base64_decode("Zm9"), FormatError);
    EXPECT_THROW(base64_decode("Zm=v"), FormatError);
    EXPECT_THROW(base64_decode("Zm9*"), FormatError);
}

TEST(HtmlReport, MarkdownTablesParseBackToTheirCells) {
    const std::vector<ReportRow> rows = {{"RANSAC-50k / 3DMatch", summary(0.883, 0.5, 88)},
                                         {"PointDSC | W", summary(0.9, 0.8, 0)}};
    // A '|' in a label would break the pipe table: report.hpp does not escape it, so test the
    // parser's error rather than a silent column shift.
    EXPECT_THROW(summary_table(rows), FormatError);
    const Table t = summary_table({rows[0]});
    ASSERT_EQ(t.header.size(), 11u);
    EXPECT_EQ(t.header[0], "method");
    EXPECT_EQ(t.header[2], "RR (%)");
    EXPECT_FALSE(t.right_align[0]);
    EXPECT_TRUE(t.right_align[2]);
    ASSERT_EQ(t.rows.size(), 1u);
    EXPECT_EQ(t.rows[0][0], "RANSAC-50k / 3DMatch");
    EXPECT_EQ(t.rows[0][2], "88.30");
    EXPECT_EQ(t.rows[0][5], "6.50");  // TE in cm
    EXPECT_THROW(parse_markdown_table("| a | b |\n| c | d |\n"), FormatError);
    EXPECT_THROW(parse_markdown_table("| a | b |\n|---|---|\n| 1 |\n"), FormatError);
    EXPECT_THROW(parse_markdown_table("a | b\n"), FormatError);

    const auto d =
        summary_deltas({{"PointDSC", summary(0.8, 0.7, 80), summary(0.7, 0.75, 0)}}, {"RR", "RE"});
    const Table dt = delta_table(d);
    EXPECT_EQ(dt.header, (std::vector<std::string>{"method", "RR W", "RR Wo", "\xCE\x94RR", "RE W",
                                                   "RE Wo", "\xCE\x94RE"}));
    EXPECT_EQ(dt.rows[0],
              (std::vector<std::string>{"PointDSC", "80.00", "70.00", "+10.00", "2.10", "-", "-"}));
}

TEST(HtmlReport, SelfContainedWellFormedAndImagesDecodeBack) {
    HtmlReport r("W vs Wo <seed 0> & friends");
    r.section("Summary");
    r.paragraph("Data from https://example.org/3dmatch, never fetched.");
    r.table(summary_table({{"RANSAC / 3DMatch", summary(0.883, 0.5, 88)},
                           {"PointDSC W / 3DMatch", summary(0.91, 0.8, 91)}}),
            "Registration on 3DMatch");
    r.section("Curves");
    Series s{"PointDSC", {0, 5, 10, 15}, {0, 60, 85, 91}};
    r.svg(line_chart_svg({s}), "RR vs rotation threshold");
    r.section("Deltas", 3);
    BarChart b{{"\xCE\x94RR"}, {"PointDSC"}, {{1.5}}};
    r.svg(bar_chart_svg(b));
    r.section("Pairs");
    const ColorImage img = gradient(64, 48);
    const std::string png = io::encode_png(img);
    r.png(png, "pair <1>", "a pair", 320);
    r.image(gradient(30, 20), "second");
    r.preformatted("{\"RR\": 88.3}");
    const std::string html = r.html();

    expect_self_contained(html);
    EXPECT_EQ(html.rfind("<!DOCTYPE html>", 0), 0u);
    EXPECT_NE(html.find("<title>W vs Wo &lt;seed 0&gt; &amp; friends</title>"), std::string::npos);
    EXPECT_NE(html.find("https:&#47;&#47;example.org"), std::string::npos);  // text, escaped
    EXPECT_EQ(count_of(html, "<svg"), 3u);  // the line chart clips its plot with a nested <svg>
    EXPECT_EQ(count_of(html, "<section"), 4u);
    EXPECT_EQ(count_of(html, "<tr>"), 3u);
    EXPECT_EQ(count_of(html, "<td class=\"num\">88.30</td>"), 2u);  // RR and scene RR
    EXPECT_EQ(count_of(html, "<li><a href=\"#"), 3u);               // level-2 sections only
    EXPECT_EQ(count_of(html, "width=\"320\""), 1u);
    // Both images are there, and the first data URI decodes to the very bytes we embedded.
    const auto srcs = src_values(html);
    ASSERT_EQ(srcs.size(), 2u);
    const std::string decoded =
        base64_decode(srcs[0].substr(std::string("data:image/png;base64,").size()));
    EXPECT_EQ(decoded, png);
    EXPECT_EQ(io::decode_color_image(decoded, "embedded").data, img.data);
    const ColorImage second = io::decode_color_image(
        base64_decode(srcs[1].substr(std::string("data:image/png;base64,").size())), "second");
    EXPECT_EQ(second.width, 30);
    EXPECT_EQ(second.data, gradient(30, 20).data);

    const auto path = test::scratch_dir() / "report.html";
    r.write(path);
    EXPECT_EQ(io::read_file(path), html);
    EXPECT_EQ(html, r.html());  // deterministic
}

TEST(HtmlReport, RejectsExternalReferencesAndNonPng) {
    HtmlReport r("x");
    EXPECT_THROW(r.svg("<svg><image href=\"a.png\"/></svg>"), InvalidArgument);
    EXPECT_THROW(r.svg("<svg><rect fill=\"url(http:x)\"/></svg>"), InvalidArgument);
    EXPECT_THROW(r.svg("<svg><script>alert(1)</script></svg>"), InvalidArgument);
    EXPECT_THROW(r.svg("<div>not svg</div>"), InvalidArgument);
    EXPECT_THROW(r.png("GIF89a....", "gif"), InvalidArgument);
    EXPECT_THROW(r.section("h", 4), InvalidArgument);
    Table bad{{"a", "b"}, {{"1"}}, {}};
    EXPECT_THROW(r.table(bad), InvalidArgument);
    EXPECT_NO_THROW(
        r.svg("<svg xmlns=\"http://www.w3.org/2000/svg\"><rect fill=\"url(#g)\"/></svg>"));
    expect_self_contained(r.html());
}

// A full report on the real redkitchen pair 0/6 (photos of frames 300 and 0): what `gmf experiment`
// will write. The file stays in the scratch folder for a look in a browser.
TEST(HtmlReport, RealPairReport) {
    GMF_REQUIRE_DATA(test::real_pair06_dir());
    GMF_REQUIRE_DATA(test::real_pair06_frames());
    const test::RealPair06 pair = test::load_real_pair06();
    const CameraView view{pair.K};
    const Correspondences c = test::real_pair06_correspondences(pair, 25);
    const auto labels = correspondence::inlier_labels(c, pair.T_tgt_src, 0.10);

    // A hand-made result set for the curves: RE/TE spread like a real run's.
    const Protocol p;
    std::vector<PairResult> w, wo;
    for (int k = 0; k < 60; ++k) {
        for (auto* set : {&w, &wo}) {
            PairResult r;
            r.scene = k < 30 ? "kitchen" : "home";
            r.valid = k % 17 != 0;
            const double scale = set == &w ? 1.0 : 1.3;
            r.T_tgt_src =
                make_transform(Eigen::AngleAxisd(scale * 0.35 * std::pow(1.07, k) * M_PI / 180,
                                                 Eigen::Vector3d::UnitZ())
                                   .matrix(),
                               Eigen::Vector3d(scale * 0.01 * std::pow(1.06, k), 0, 0));
            r.input_inlier_ratio =
                0.02 + 0.6 * std::fmod(k * 0.377, 1.0) * std::fmod(k * 0.611, 1.0);
            r.inliers.f1 = 0.5 + 0.4 * std::fmod(k * 0.29, 1.0) / scale;
            score_pair(r, p);
            set->push_back(r);
        }
    }
    ChartOptions co;
    co.y_min = 0;
    co.y_max = 100;
    co.x_label = "rotation threshold (\xC2\xB0)";
    co.y_label = "RR (%)";
    co.title = "Registration recall vs rotation threshold (TE < 30 cm)";
    const std::string rot =
        line_chart_svg({recall_series(recall_vs_rotation(w, p), "PointDSC W"),
                        recall_series(recall_vs_rotation(wo, p), "PointDSC Wo")},
                       co);
    co.x_label = "translation threshold (cm)";
    co.title = "Registration recall vs translation threshold (RE < 15\xC2\xB0)";
    const std::string tra =
        line_chart_svg({recall_series(recall_vs_translation(w, p), "PointDSC W", 100.0),
                        recall_series(recall_vs_translation(wo, p), "PointDSC Wo", 100.0)},
                       co);
    ChartOptions ho;
    ho.title = "Input inlier ratio";
    ho.x_label = "inlier ratio (%)";
    ho.y_label = "pairs";
    const std::string hist = histogram_svg(inlier_ratio_histogram(w, 20), ho);
    const auto deltas = summary_deltas(
        {{"PointDSC", summarize(w), summarize(wo)}, {"PointCN", summarize(wo), summarize(w)}},
        {"RR", "scene RR", "IP", "IR", "F1", "RE"});
    ChartOptions bo;
    bo.title = "W - Wo";
    bo.y_label = "difference (points)";
    const std::string bars = bar_chart_svg(delta_chart(deltas), bo);

    Render2DOptions o2;
    o2.lines.max_lines = 120;
    const auto r2 = render_correspondences_2d(pair.src_frame.color, view, pair.tgt_frame.color,
                                              view, c, labels, o2);
    Render3DOptions o3;
    o3.width = 720;
    o3.height = 480;
    o3.separation = 0.6;
    o3.lines.max_lines = 120;
    const auto r3 = render_correspondences_3d(pair.src, pair.tgt, pair.T_tgt_src, c, labels, o3);

    HtmlReport rep("Experiment demo: PointDSC with and without images");
    rep.section("Summary");
    rep.table(summary_table(
        {{"PointDSC W / 3DMatch", summarize(w)}, {"PointDSC Wo / 3DMatch", summarize(wo)}}));
    rep.table(delta_table(deltas), "W - Wo per method");
    rep.svg(bars, "Differences of W over Wo; RE is in degrees.");
    rep.section("Curves");
    rep.svg(rot);
    rep.svg(tra);
    rep.svg(hist);
    rep.section("Pair 7-scenes-redkitchen 0 / 6");
    rep.paragraph(std::to_string(c.size()) + " correspondences; " +
                  std::to_string(r2.outside_image) + " have an end outside its photo.");
    rep.image(r2.image, "2-D correspondences", "Frames 300 (source) and 0 (target)");
    rep.image(r3.image, "3-D correspondences", "Source (orange) under the ground truth, shifted");
    const auto path = test::scratch_dir() / "demo_report.html";
    rep.write(path);
    const std::string html = io::read_file(path);
    expect_self_contained(html);
    EXPECT_EQ(count_of(html, "data:image/png;base64,"), 2u);
    EXPECT_EQ(count_of(html, "<svg"), 4u + 2u);  // line charts hold a nested clipping <svg>
    std::printf("[demo report] %s (%zu bytes)\n", path.c_str(), html.size());
}

// The 3-D viewer's data: an even stride of at most max_points finite points per cloud as
// little-endian float32, the poses row-major, and nothing that could end its <script> early.
TEST(PointViewer, EmbedsTheCloudsAndPosesAndRefusesBadInput) {
    PointCloud src, tgt;
    for (int k = 0; k < 10; ++k) src.points.emplace_back(k, 2 * k, 0.5);
    src.points.emplace_back(NAN, 0, 0);  // left out
    for (int k = 0; k < 4; ++k) tgt.points.emplace_back(0, k, 1);
    Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
    T(0, 3) = 1.5;
    PointViewerOptions o;
    o.max_points = 5;
    const std::string h =
        point_viewer_html(src, tgt, {{"ground truth", T, "a </script> in a note"}}, "v-1", o);
    const std::string open = "<script type=\"application/json\">";
    const auto b = h.find(open) + open.size();
    const std::string text = h.substr(b, h.find("</script>", b) - b);
    EXPECT_EQ(text.find("</"), std::string::npos);
    const auto j = nlohmann::json::parse(text);
    const std::string xyz = base64_decode(j["source"]["xyz"].get<std::string>());
    ASSERT_EQ(xyz.size(), 5u * 3 * 4);  // 5 of the 10 finite points
    float second_x;
    std::memcpy(&second_x, xyz.data() + 12, 4);
    EXPECT_EQ(second_x, 2.0f);  // stride 2
    EXPECT_EQ(base64_decode(j["target"]["xyz"].get<std::string>()).size(), 4u * 3 * 4);
    EXPECT_EQ(j["poses"][0]["T_tgt_src"][3], 1.5);
    EXPECT_EQ(j["poses"][0]["note"], "a </script> in a note");
    // Both clouds framed as the first pose places them: x in [0, 10.5], y in [0, 18], z in [0.5, 1].
    EXPECT_EQ(j["centre"], (nlohmann::json{5.25, 9.0, 0.75}));
    EXPECT_EQ(count_of(h, "data-pose=\""), 1u);
    EXPECT_EQ(markup_problem(h), "");

    EXPECT_THROW(point_viewer_html(src, tgt, {}, "v", o), InvalidArgument);
    EXPECT_THROW(point_viewer_html(src, tgt, {{"x", T, ""}}, "bad id", o), InvalidArgument);
    T(1, 1) = NAN;
    EXPECT_THROW(point_viewer_html(src, tgt, {{"x", T, ""}}, "v", o), InvalidArgument);
    PointCloud none;
    none.points.emplace_back(NAN, NAN, NAN);
    EXPECT_THROW(point_viewer_html(none, tgt, {{"x", Eigen::Matrix4d::Identity(), ""}}, "v", o),
                 InvalidArgument);
    o.point_size = 0;
    EXPECT_THROW(o.validate(), InvalidArgument);
    // A report with a viewer carries its script once, after the content.
    HtmlReport r("viewer");
    r.section("3-D");
    r.viewer(src, tgt, {{"a", Eigen::Matrix4d::Identity(), ""}});
    r.viewer(src, tgt, {{"b", Eigen::Matrix4d::Identity(), ""}});
    const std::string page = r.html();
    EXPECT_EQ(count_of(page, "function Viewer("), 1u);
    EXPECT_EQ(count_of(page, "id=\"viewer-2\""), 1u);
    expect_self_contained(page);
}
