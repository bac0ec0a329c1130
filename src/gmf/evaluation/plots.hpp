// SPDX-License-Identifier: MIT
// Small SVG charts for the experiment reports (line chart, histogram, grouped signed bars), written
// by hand so a report needs no plotting library and opens offline. The output is deterministic:
// every coordinate is printed with fixed precision in the C locale's format, so the same data gives
// the same bytes (reports are diffed across runs). Non-finite values are skipped, never drawn, and
// the chart says how many it skipped, so a NaN never turns into invalid SVG or a silent gap.
#pragma once

#include <cstddef>
#include <limits>
#include <string>
#include <vector>

namespace gmf::evaluation {

struct ChartOptions {
    int width = 640;    // [px], >= 160
    int height = 360;   // [px], >= 120
    std::string title;  // escaped; empty = none
    std::string x_label;
    std::string y_label;
    int tick_precision = -1;  // decimals of tick labels; -1 = from the tick step
    // Fixed axis ranges; NaN = from the data (a fixed range still widens to include 0 for bars).
    double x_min = std::numeric_limits<double>::quiet_NaN();
    double x_max = std::numeric_limits<double>::quiet_NaN();
    double y_min = std::numeric_limits<double>::quiet_NaN();
    double y_max = std::numeric_limits<double>::quiet_NaN();
    bool markers = true;  // a dot per data point (with a <title> tooltip)
    void validate() const;
};

// One named curve; x and y must have the same length.
struct Series {
    std::string name;
    std::vector<double> x;
    std::vector<double> y;
};

// Lines through the finite (x, y) points of each series; a non-finite point breaks the line.
// InvalidArgument when x and y lengths differ or the options are out of range.
std::string line_chart_svg(const std::vector<Series>& series, const ChartOptions& options = {});

// Counts of values in `bins` equal bins over [lo, hi]; the last bin is closed on the right.
struct Histogram {
    double lo = 0.0;
    double hi = 1.0;
    std::vector<std::size_t> counts;
    std::size_t non_finite = 0;    // NaN/inf values, not counted
    std::size_t out_of_range = 0;  // finite values outside [lo, hi], not counted
    std::size_t total() const;     // counted values
};

// lo/hi NaN = the finite data's min/max. InvalidArgument for bins < 1 or hi < lo.
Histogram make_histogram(const std::vector<double>& values, int bins,
                         double lo = std::numeric_limits<double>::quiet_NaN(),
                         double hi = std::numeric_limits<double>::quiet_NaN());

std::string histogram_svg(const Histogram& histogram, const ChartOptions& options = {});

// Grouped bars: values[s][g] is series s in group g (e.g. series = methods, groups = "ΔRR",
// "ΔF1"). Values may be negative (W-vs-Wo deltas): bars grow from a zero line. InvalidArgument
// when values' shape is not series.size() x groups.size().
struct BarChart {
    std::vector<std::string> groups;
    std::vector<std::string> series;
    std::vector<std::vector<double>> values;
};
std::string bar_chart_svg(const BarChart& chart, const ChartOptions& options = {});

// &, <, >, " and ' as entities, and "://" as ":&#47;&#47;" so that text (a path, a label) never
// reads as an external reference in a report that must have none. Shared with html_report.
std::string escape_xml(const std::string& text);

// `v` with `decimals` digits after the point ("%.*f"); "-0.00" is printed as "0.00".
std::string fixed(double v, int decimals);

}  // namespace gmf::evaluation
