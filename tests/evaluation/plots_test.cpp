// SPDX-License-Identifier: MIT
#include "gmf/evaluation/plots.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <regex>

#include "evaluation/markup_check.hpp"
#include "gmf/core/error.hpp"

using namespace gmf::evaluation;
using gmf::test::count_of;
using gmf::test::markup_problem;

namespace {

struct Pt {
    double x, y;
};

// The vertices of every <polyline> in order of appearance.
std::vector<std::vector<Pt>> polylines(const std::string& svg) {
    std::vector<std::vector<Pt>> out;
    const std::regex line("<polyline[^>]* points=\"([^\"]*)\"");
    for (auto it = std::sregex_iterator(svg.begin(), svg.end(), line); it != std::sregex_iterator();
         ++it) {
        std::vector<Pt> pts;
        const std::string p = (*it)[1];
        const std::regex pair("(-?[0-9.]+),(-?[0-9.]+)");
        for (auto jt = std::sregex_iterator(p.begin(), p.end(), pair); jt != std::sregex_iterator();
             ++jt) {
            pts.push_back({std::stod((*jt)[1]), std::stod((*jt)[2])});
        }
        out.push_back(pts);
    }
    return out;
}

struct Bar {
    double x, y, w, h;
    std::string title;
};
std::vector<Bar> bars(const std::string& svg) {
    std::vector<Bar> out;
    const std::regex rect(
        "<rect x=\"([0-9.]+)\" y=\"([0-9.]+)\" width=\"([0-9.]+)\" height=\"([0-9.]+)\" "
        "fill=\"[^\"]+\"><title>([^<]*)</title>");
    for (auto it = std::sregex_iterator(svg.begin(), svg.end(), rect); it != std::sregex_iterator();
         ++it) {
        out.push_back({std::stod((*it)[1]), std::stod((*it)[2]), std::stod((*it)[3]),
                       std::stod((*it)[4]), (*it)[5]});
    }
    return out;
}

// y of the zero line of a bar chart (the 1.5-px black line).
double zero_line(const std::string& svg) {
    std::smatch m;
    const std::regex re(
        "<line x1=\"[0-9.]+\" y1=\"([0-9.]+)\"[^>]*stroke=\"#000000\" stroke-width=\"1.50\"");
    EXPECT_TRUE(std::regex_search(svg, m, re));
    return m.empty() ? NAN : std::stod(m[1]);
}

}  // namespace

TEST(Plots, FixedAndEscape) {
    EXPECT_EQ(fixed(1.23456, 2), "1.23");
    EXPECT_EQ(fixed(-0.001, 2), "0.00");  // never "-0.00"
    EXPECT_EQ(fixed(-1.5, 0), "-2");
    EXPECT_EQ(fixed(NAN, 2), "nan");
    EXPECT_EQ(escape_xml("a<b & \"c\" 'd'>"), "a&lt;b &amp; &quot;c&quot; &#39;d&#39;&gt;");
    EXPECT_EQ(escape_xml("see https://x.org"), "see https:&#47;&#47;x.org");
    EXPECT_EQ(escape_xml(std::string("a\x01"
                                     "b")),
              "a b");  // not allowed in XML at all
}

TEST(Plots, LineChartMapsDataLinearlyIntoTheFrame) {
    ChartOptions o;
    o.title = "RR vs <threshold> & more";
    o.x_label = "rotation threshold (°)";
    o.y_label = "RR (%)";
    o.x_min = 0;
    o.x_max = 10;
    o.y_min = 0;
    o.y_max = 100;
    Series a{"PointDSC W", {0, 5, 10}, {0, 50, 100}};
    Series b{"PointDSC Wo", {0, 5, 10}, {10, 20, 30}};
    const std::string svg = line_chart_svg({a, b}, o);
    EXPECT_EQ(markup_problem(svg), "");
    EXPECT_EQ(svg.rfind("<svg xmlns=\"http://www.w3.org/2000/svg\"", 0), 0u);
    EXPECT_NE(svg.find("RR vs &lt;threshold&gt; &amp; more"), std::string::npos);
    EXPECT_NE(svg.find(">PointDSC W<"), std::string::npos);  // legend entries
    EXPECT_NE(svg.find(">PointDSC Wo<"), std::string::npos);
    const auto lines = polylines(svg);
    ASSERT_EQ(lines.size(), 2u);
    ASSERT_EQ(lines[0].size(), 3u);
    // (5, 50) is exactly half-way between (0, 0) and (10, 100) in pixels too (to the 0.01 printed).
    EXPECT_NEAR(lines[0][1].x, (lines[0][0].x + lines[0][2].x) / 2, 0.011);
    EXPECT_NEAR(lines[0][1].y, (lines[0][0].y + lines[0][2].y) / 2, 0.011);
    EXPECT_LT(lines[0][2].y, lines[0][0].y);  // larger values are higher up (smaller SVG y)
    // Series b at y = 10 lies a tenth of the way up the frame that series a spans.
    const double h = lines[0][0].y - lines[0][2].y;
    EXPECT_NEAR(lines[1][0].y, lines[0][0].y - 0.1 * h, 0.011);
    EXPECT_GT(h, 150.0);
    // Ticks 0, 20, ..., 100 on y.
    for (const char* t : {">0<", ">20<", ">40<", ">60<", ">80<", ">100<"}) {
        EXPECT_NE(svg.find(t), std::string::npos) << t;
    }
    EXPECT_EQ(svg, line_chart_svg({a, b}, o));  // deterministic to the byte
}

TEST(Plots, NonFiniteValuesAreSkippedWithANoteAndBreakTheLine) {
    Series s{"m", {0, 1, 2, 3, 4}, {1, 2, NAN, 4, INFINITY}};
    const std::string svg = line_chart_svg({s});
    EXPECT_EQ(markup_problem(svg), "");
    EXPECT_NE(svg.find("note: 2 non-finite points skipped"), std::string::npos);
    const auto lines = polylines(svg);
    ASSERT_EQ(lines.size(), 2u);  // (0,1)-(1,2), then (3,4) alone
    EXPECT_EQ(lines[0].size(), 2u);
    EXPECT_EQ(lines[1].size(), 1u);
    EXPECT_EQ(svg.find("nan"), std::string::npos);
    EXPECT_EQ(svg.find("inf"), std::string::npos);
    EXPECT_EQ(count_of(svg, "<circle"), 3u);

    const std::string none = line_chart_svg({Series{"x", {NAN}, {1}}});
    EXPECT_EQ(markup_problem(none), "");
    EXPECT_NE(none.find("no data"), std::string::npos);
    EXPECT_NE(none.find("note: 1 non-finite point skipped"), std::string::npos);
    EXPECT_NE(line_chart_svg({}).find("no data"), std::string::npos);
    // One distinct value: a widened range, never a division by zero.
    const std::string flat = line_chart_svg({Series{"c", {1, 1}, {5, 5}}});
    EXPECT_EQ(flat.find("nan"), std::string::npos);
    EXPECT_EQ(markup_problem(flat), "");
}

TEST(Plots, BadInputThrows) {
    EXPECT_THROW(line_chart_svg({Series{"a", {1, 2}, {1}}}), gmf::InvalidArgument);
    ChartOptions o;
    o.width = 10;
    EXPECT_THROW(line_chart_svg({}, o), gmf::InvalidArgument);
    o = {};
    o.y_min = 5;
    o.y_max = 1;
    EXPECT_THROW(line_chart_svg({}, o), gmf::InvalidArgument);
    EXPECT_THROW(make_histogram({1.0}, 0), gmf::InvalidArgument);
    EXPECT_THROW(make_histogram({1.0}, 5, 2.0, 1.0), gmf::InvalidArgument);
    BarChart c{{"a", "b"}, {"m"}, {{1.0}}};
    EXPECT_THROW(bar_chart_svg(c), gmf::InvalidArgument);
}

TEST(Plots, HistogramCountsWithClosedLastBin) {
    std::vector<double> v = {0.05, 0.15, 0.25, 0.35, 0.45, 0.55, 0.65, 0.75,
                             0.85, 0.95, 1.0,  0.0,  NAN,  2.0,  -0.1};
    const Histogram h = make_histogram(v, 10, 0.0, 1.0);
    ASSERT_EQ(h.counts.size(), 10u);
    EXPECT_EQ(h.counts[0], 2u);  // 0.0 and 0.05
    for (int b = 1; b < 9; ++b) EXPECT_EQ(h.counts[b], 1u) << b;
    EXPECT_EQ(h.counts[9], 2u);  // 0.95 and 1.0 (closed on the right)
    EXPECT_EQ(h.non_finite, 1u);
    EXPECT_EQ(h.out_of_range, 2u);
    EXPECT_EQ(h.total(), 12u);

    ChartOptions o;
    o.x_label = "inlier ratio";
    const std::string svg = histogram_svg(h, o);
    EXPECT_EQ(markup_problem(svg), "");
    const auto b = bars(svg);
    ASSERT_EQ(b.size(), 10u);
    // Bar heights are proportional to the counts: the doubled bins are twice as tall.
    EXPECT_NEAR(b[0].h, 2 * b[1].h, 0.02);
    EXPECT_NEAR(b[9].h, 2 * b[5].h, 0.02);
    EXPECT_NE(b[9].title.find(": 2"), std::string::npos);
    EXPECT_NE(svg.find("note: 1 non-finite value skipped"), std::string::npos);
    EXPECT_NE(svg.find("note: 2 values outside [0.000, 1.000] skipped"), std::string::npos);

    // Range from the data when not given.
    const Histogram d = make_histogram({3, 4, 5}, 2);
    EXPECT_EQ(d.lo, 3);
    EXPECT_EQ(d.hi, 5);
    EXPECT_EQ(d.counts[0] + d.counts[1], 3u);
    EXPECT_NE(histogram_svg(make_histogram({NAN}, 4)).find("no data"), std::string::npos);
}

TEST(Plots, SignedBarsGrowFromTheZeroLine) {
    BarChart c;
    c.groups = {"\xCE\x94RR",
                "\xCE\x94"
                "F1"};
    c.series = {"PointDSC", "PointCN"};
    c.values = {{2.5, -1.0}, {-4.0, NAN}};
    ChartOptions o;
    o.title = "W - Wo";
    const std::string svg = bar_chart_svg(c, o);
    EXPECT_EQ(markup_problem(svg), "");
    const double zero = zero_line(svg);
    const auto b = bars(svg);
    ASSERT_EQ(b.size(), 3u);  // the NaN bar is not drawn
    // PointDSC ΔRR = +2.5: above the line, ending on it.
    EXPECT_NEAR(b[0].y + b[0].h, zero, 0.02);
    // PointCN ΔRR = -4.0: below the line, starting on it, 1.6 x as long as +2.5.
    EXPECT_NEAR(b[1].y, zero, 0.02);
    EXPECT_NEAR(b[1].h, 1.6 * b[0].h, 0.05);
    EXPECT_NEAR(b[2].y, zero, 0.02);  // PointDSC ΔF1 = -1.0
    EXPECT_NEAR(b[2].h, 0.4 * b[0].h, 0.05);
    EXPECT_NE(svg.find(">+2.50<"), std::string::npos);  // signed value labels
    EXPECT_NE(svg.find(">-4.00<"), std::string::npos);
    EXPECT_NE(svg.find(">n/a<"), std::string::npos);
    EXPECT_NE(svg.find("note: 1 non-finite value skipped (PointCN / \xCE\x94"
                       "F1)"),
              std::string::npos);
    EXPECT_EQ(svg.find("nan"), std::string::npos);
    EXPECT_EQ(svg, bar_chart_svg(c, o));
}
