// SPDX-License-Identifier: MIT
#include "gmf/evaluation/plots.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "gmf/core/error.hpp"

namespace gmf::evaluation {

namespace {

// A colour-blind-friendly qualitative palette; series k takes colour k mod 8.
const char* const kPalette[] = {"#1f77b4", "#ff7f0e", "#2ca02c", "#d62728",
                                "#9467bd", "#8c564b", "#e377c2", "#17becf"};
const char* colour(std::size_t k) { return kPalette[k % 8]; }

constexpr double kCharWidth = 7.0;  // average glyph width of 12 px sans-serif, for layout only

std::string px(double v) { return fixed(v, 2); }

struct Axis {
    double lo = 0, hi = 1, step = 0.2;
    int decimals = 1;
    std::vector<double> ticks;
};

// "Nice" ticks (1, 2, 2.5, 5 x 10^k) covering [lo, hi]; extends the range to whole steps when
// `snap`, so the data never touches the frame edge unless the caller fixed the range.
Axis make_axis(double lo, double hi, bool snap_lo, bool snap_hi, int precision, bool integer) {
    if (!(hi > lo)) {
        const double pad = lo == 0 ? 1.0 : std::abs(lo) * 0.5;
        lo -= pad;
        hi += pad;
    }
    const double raw = (hi - lo) / 5.0;
    const double mag = std::pow(10.0, std::floor(std::log10(raw)));
    double step = mag * 10;
    for (double m : {1.0, 2.0, 2.5, 5.0, 10.0}) {
        if (m * mag >= raw) {
            step = m * mag;
            break;
        }
    }
    if (integer) step = std::max(1.0, std::round(step));
    Axis a;
    a.step = step;
    a.lo = snap_lo ? std::floor(lo / step + 1e-9) * step : lo;
    a.hi = snap_hi ? std::ceil(hi / step - 1e-9) * step : hi;
    if (!(a.hi > a.lo)) a.hi = a.lo + step;
    if (precision >= 0) {
        a.decimals = precision;
    } else {
        a.decimals = 0;
        while (a.decimals < 6) {
            const double s = step * std::pow(10.0, a.decimals);
            if (std::abs(s - std::round(s)) < 1e-6 * std::max(1.0, s)) break;
            ++a.decimals;
        }
    }
    const double first = std::ceil(a.lo / step - 1e-9) * step;
    for (int k = 0; k < 100; ++k) {
        const double t = first + k * step;
        if (t > a.hi + 1e-9 * step) break;
        a.ticks.push_back(std::abs(t) < 1e-12 * step ? 0.0 : t);
    }
    return a;
}

// The plot frame inside the SVG and the mappings from data to pixels.
struct Frame {
    double left, top, right, bottom;
    Axis x, y;
    double sx(double v) const { return left + (v - x.lo) / (x.hi - x.lo) * (right - left); }
    double sy(double v) const { return bottom - (v - y.lo) / (y.hi - y.lo) * (bottom - top); }
};

struct LegendLayout {
    std::vector<std::pair<double, double>> pos;  // item origin, relative to the legend's top
    double height = 0;
};

LegendLayout layout_legend(const std::vector<std::string>& names, double width) {
    LegendLayout l;
    double x = 0, y = 0;
    for (const auto& n : names) {
        const double w = 28 + kCharWidth * double(n.size()) + 12;
        if (x > 0 && x + w > width) {
            x = 0;
            y += 18;
        }
        l.pos.emplace_back(x, y);
        x += w;
    }
    l.height = names.empty() ? 0 : y + 18;
    return l;
}

class Svg {
   public:
    explicit Svg(const ChartOptions& o) {
        out_ = "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" + std::to_string(o.width) +
               "\" height=\"" + std::to_string(o.height) + "\" viewBox=\"0 0 " +
               std::to_string(o.width) + " " + std::to_string(o.height) +
               "\" font-family=\"sans-serif\" font-size=\"12\">\n";
        out_ += "<rect width=\"" + std::to_string(o.width) + "\" height=\"" +
                std::to_string(o.height) + "\" fill=\"#ffffff\"/>\n";
        if (!o.title.empty()) {
            text(o.width / 2.0, 20, o.title, "middle", "font-size=\"14\" font-weight=\"bold\"");
        }
    }
    void raw(const std::string& s) { out_ += s; }
    void text(double x, double y, const std::string& s, const char* anchor,
              const std::string& extra = {}) {
        out_ += "<text x=\"" + px(x) + "\" y=\"" + px(y) + "\" text-anchor=\"" + anchor + "\"" +
                (extra.empty() ? "" : " " + extra) + ">" + escape_xml(s) + "</text>\n";
    }
    void line(double x1, double y1, double x2, double y2, const char* stroke, double width = 1) {
        out_ += "<line x1=\"" + px(x1) + "\" y1=\"" + px(y1) + "\" x2=\"" + px(x2) + "\" y2=\"" +
                px(y2) + "\" stroke=\"" + stroke + "\" stroke-width=\"" + px(width) + "\"/>\n";
    }
    void rect(double x, double y, double w, double h, const char* fill,
              const std::string& tooltip = {}) {
        out_ += "<rect x=\"" + px(x) + "\" y=\"" + px(y) + "\" width=\"" + px(w) + "\" height=\"" +
                px(h) + "\" fill=\"" + fill + "\"";
        out_ += tooltip.empty() ? "/>\n" : "><title>" + escape_xml(tooltip) + "</title></rect>\n";
    }
    std::string finish() { return out_ + "</svg>\n"; }

   private:
    std::string out_;
};

// Frame, grid, ticks and axis labels. `legend_height` and `notes` reserve room at the bottom.
Frame draw_frame(Svg& svg, const ChartOptions& o, const Axis& x, const Axis& y,
                 double legend_height, std::size_t notes, bool x_ticks) {
    Frame f;
    f.x = x;
    f.y = y;
    double label_w = 0;
    for (double t : y.ticks)
        label_w = std::max(label_w, kCharWidth * double(fixed(t, y.decimals).size()));
    f.left = 14 + label_w + (o.y_label.empty() ? 0 : 18);
    f.right = o.width - 16.0;
    f.top = o.title.empty() ? 14.0 : 34.0;
    f.bottom =
        o.height - 30.0 - (o.x_label.empty() ? 0 : 16) - legend_height - 16.0 * double(notes);
    if (f.bottom < f.top + 20) f.bottom = f.top + 20;  // tiny charts: keep a frame, never flip it
    for (double t : y.ticks) {
        const double py = f.sy(t);
        svg.line(f.left, py, f.right, py, "#e0e0e0");
        svg.text(f.left - 5, py + 4, fixed(t, y.decimals), "end");
    }
    if (x_ticks) {
        for (double t : x.ticks) {
            const double pxx = f.sx(t);
            svg.line(pxx, f.top, pxx, f.bottom, "#f0f0f0");
            svg.line(pxx, f.bottom, pxx, f.bottom + 4, "#333333");
            svg.text(pxx, f.bottom + 16, fixed(t, x.decimals), "middle");
        }
    }
    svg.raw("<rect x=\"" + px(f.left) + "\" y=\"" + px(f.top) + "\" width=\"" +
            px(f.right - f.left) + "\" height=\"" + px(f.bottom - f.top) +
            "\" fill=\"none\" stroke=\"#333333\"/>\n");
    if (!o.x_label.empty()) svg.text((f.left + f.right) / 2, f.bottom + 32, o.x_label, "middle");
    if (!o.y_label.empty()) {
        const double cy = (f.top + f.bottom) / 2;
        svg.text(14, cy, o.y_label, "middle",
                 "transform=\"rotate(-90 " + px(14) + " " + px(cy) + ")\"");
    }
    return f;
}

double legend_top(const Frame& f, const ChartOptions& o) {
    return f.bottom + 30.0 + (o.x_label.empty() ? 0 : 16);
}

void draw_legend(Svg& svg, const LegendLayout& l, const std::vector<std::string>& names,
                 double left, double top) {
    for (std::size_t k = 0; k < names.size(); ++k) {
        const double x = left + l.pos[k].first, y = top + l.pos[k].second;
        svg.rect(x, y + 4, 20, 8, colour(k));
        svg.text(x + 26, y + 12, names[k], "start");
    }
}

void draw_notes(Svg& svg, const std::vector<std::string>& notes, double left, double bottom) {
    for (std::size_t k = 0; k < notes.size(); ++k) {
        svg.text(left, bottom - 6 - 16.0 * double(notes.size() - 1 - k), notes[k], "start",
                 "fill=\"#b00020\"");
    }
}

std::string no_data(const ChartOptions& o, const std::vector<std::string>& notes) {
    Svg svg(o);
    svg.text(o.width / 2.0, o.height / 2.0, "no data", "middle", "fill=\"#666666\"");
    draw_notes(svg, notes, 8, o.height);
    return svg.finish();
}

std::string plural(std::size_t n, const char* what) {
    return std::to_string(n) + " " + what + (n == 1 ? "" : "s");
}

}  // namespace

void ChartOptions::validate() const {
    if (width < 160 || width > 10000) {
        throw InvalidArgument("ChartOptions.width = " + std::to_string(width) +
                              ": must be in [160, 10000]");
    }
    if (height < 120 || height > 10000) {
        throw InvalidArgument("ChartOptions.height = " + std::to_string(height) +
                              ": must be in [120, 10000]");
    }
    if (tick_precision < -1 || tick_precision > 9) {
        throw InvalidArgument("ChartOptions.tick_precision = " + std::to_string(tick_precision) +
                              ": must be -1 (auto) or in [0, 9]");
    }
    const auto check = [](double lo, double hi, const char* name) {
        if (std::isinf(lo) || std::isinf(hi) ||
            (!std::isnan(lo) && !std::isnan(hi) && !(hi > lo))) {
            throw InvalidArgument(std::string("ChartOptions.") + name +
                                  "_min/max = " + std::to_string(lo) + ", " + std::to_string(hi) +
                                  ": must be finite with max > min (NaN = from the data)");
        }
    };
    check(x_min, x_max, "x");
    check(y_min, y_max, "y");
}

std::string escape_xml(const std::string& text) {
    std::string out;
    out.reserve(text.size());
    for (std::size_t k = 0; k < text.size(); ++k) {
        const char c = text[k];
        switch (c) {
            case '&':
                out += "&amp;";
                break;
            case '<':
                out += "&lt;";
                break;
            case '>':
                out += "&gt;";
                break;
            case '"':
                out += "&quot;";
                break;
            case '\'':
                out += "&#39;";
                break;
            case ':':
                if (text.compare(k, 3, "://") == 0) {
                    out += ":&#47;&#47;";
                    k += 2;
                } else {
                    out += c;
                }
                break;
            default:
                // Control characters other than tab/newline are not allowed in XML 1.0 at all.
                if (static_cast<unsigned char>(c) < 0x20 && c != '\t' && c != '\n') {
                    out += ' ';
                } else {
                    out += c;
                }
        }
    }
    return out;
}

std::string fixed(double v, int decimals) {
    if (!std::isfinite(v)) return std::isnan(v) ? "nan" : (v > 0 ? "inf" : "-inf");
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.*f", std::clamp(decimals, 0, 12), v);
    std::string s = buf;
    if (s[0] == '-' && s.find_first_not_of("-0.") == std::string::npos) s.erase(0, 1);
    return s;
}

std::size_t Histogram::total() const {
    std::size_t n = 0;
    for (auto c : counts) n += c;
    return n;
}

std::string line_chart_svg(const std::vector<Series>& series, const ChartOptions& o) {
    o.validate();
    std::size_t skipped = 0, finite = 0;
    double xlo = INFINITY, xhi = -INFINITY, ylo = INFINITY, yhi = -INFINITY;
    for (const auto& s : series) {
        if (s.x.size() != s.y.size()) {
            throw InvalidArgument("line_chart_svg: series '" + s.name + "' has " +
                                  std::to_string(s.x.size()) + " x values but " +
                                  std::to_string(s.y.size()) + " y values");
        }
        for (std::size_t k = 0; k < s.x.size(); ++k) {
            if (!std::isfinite(s.x[k]) || !std::isfinite(s.y[k])) {
                ++skipped;
                continue;
            }
            ++finite;
            xlo = std::min(xlo, s.x[k]);
            xhi = std::max(xhi, s.x[k]);
            ylo = std::min(ylo, s.y[k]);
            yhi = std::max(yhi, s.y[k]);
        }
    }
    std::vector<std::string> notes;
    if (skipped) notes.push_back("note: " + plural(skipped, "non-finite point") + " skipped");
    if (!finite) return no_data(o, notes);
    const bool fx = !std::isnan(o.x_min) && !std::isnan(o.x_max);
    const bool fy = !std::isnan(o.y_min) && !std::isnan(o.y_max);
    const Axis ax =
        make_axis(fx ? o.x_min : xlo, fx ? o.x_max : xhi, false, false, o.tick_precision, false);
    const Axis ay =
        make_axis(fy ? o.y_min : ylo, fy ? o.y_max : yhi, !fy, !fy, o.tick_precision, false);

    std::vector<std::string> names;
    for (const auto& s : series) names.push_back(s.name);
    const LegendLayout legend = layout_legend(names, o.width - 40.0);
    Svg svg(o);
    const Frame f = draw_frame(svg, o, ax, ay, legend.height, notes.size(), true);
    // Points outside a fixed range are clipped by the frame, not moved onto it: a nested <svg>
    // clips to its viewport, and needs no id that could clash with another chart of the page.
    // The viewport is 3 px larger than the frame so that markers on its edge stay round.
    const std::string x0 = px(f.left - 3), y0 = px(f.top - 3), w = px(f.right - f.left + 6),
                      h = px(f.bottom - f.top + 6);
    svg.raw("<svg x=\"" + x0 + "\" y=\"" + y0 + "\" width=\"" + w + "\" height=\"" + h +
            "\" viewBox=\"" + x0 + " " + y0 + " " + w + " " + h + "\"" + " overflow=\"hidden\">\n");
    for (std::size_t k = 0; k < series.size(); ++k) {
        const Series& s = series[k];
        std::string pts;
        const auto flush = [&] {
            if (!pts.empty()) {
                svg.raw("<polyline fill=\"none\" stroke=\"" + std::string(colour(k)) +
                        "\" stroke-width=\"2\" points=\"" + pts + "\"/>\n");
            }
            pts.clear();
        };
        for (std::size_t i = 0; i < s.x.size(); ++i) {
            if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) {
                flush();  // a gap where the value is missing, not a line across it
                continue;
            }
            pts += (pts.empty() ? "" : " ") + px(f.sx(s.x[i])) + "," + px(f.sy(s.y[i]));
        }
        flush();
        if (o.markers) {
            for (std::size_t i = 0; i < s.x.size(); ++i) {
                if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
                svg.raw("<circle cx=\"" + px(f.sx(s.x[i])) + "\" cy=\"" + px(f.sy(s.y[i])) +
                        "\" r=\"2.5\" fill=\"" + colour(k) + "\"><title>" +
                        escape_xml(s.name + ": " + fixed(s.x[i], ax.decimals + 1) + ", " +
                                   fixed(s.y[i], ay.decimals + 1)) +
                        "</title></circle>\n");
            }
        }
    }
    svg.raw("</svg>\n");
    draw_legend(svg, legend, names, 20, legend_top(f, o));
    draw_notes(svg, notes, 8, o.height);
    return svg.finish();
}

Histogram make_histogram(const std::vector<double>& values, int bins, double lo, double hi) {
    if (bins < 1 || bins > 10000) {
        throw InvalidArgument("make_histogram: bins = " + std::to_string(bins) +
                              ": must be in [1, 10000]");
    }
    if (std::isinf(lo) || std::isinf(hi) || (!std::isnan(lo) && !std::isnan(hi) && hi < lo)) {
        throw InvalidArgument("make_histogram: range [" + std::to_string(lo) + ", " +
                              std::to_string(hi) + "]: must be finite with hi >= lo");
    }
    Histogram h;
    double dlo = INFINITY, dhi = -INFINITY;
    for (double v : values) {
        if (std::isfinite(v)) {
            dlo = std::min(dlo, v);
            dhi = std::max(dhi, v);
        }
    }
    h.lo = std::isnan(lo) ? (std::isfinite(dlo) ? dlo : 0.0) : lo;
    h.hi = std::isnan(hi) ? (std::isfinite(dhi) ? dhi : 1.0) : hi;
    if (h.hi < h.lo) h.hi = h.lo;         // a given lo above the data's max
    if (h.hi == h.lo) h.hi = h.lo + 1.0;  // one distinct value: a unit-wide range, not 0-wide bins
    h.counts.assign(std::size_t(bins), 0);
    for (double v : values) {
        if (!std::isfinite(v)) {
            ++h.non_finite;
        } else if (v < h.lo || v > h.hi) {
            ++h.out_of_range;
        } else {
            auto b = std::size_t((v - h.lo) / (h.hi - h.lo) * bins);
            ++h.counts[std::min(b, std::size_t(bins - 1))];
        }
    }
    return h;
}

std::string histogram_svg(const Histogram& h, const ChartOptions& o) {
    o.validate();
    if (!std::isfinite(h.lo) || !std::isfinite(h.hi) || !(h.hi > h.lo)) {
        throw InvalidArgument("histogram_svg: range [" + fixed(h.lo, 6) + ", " + fixed(h.hi, 6) +
                              "]: must be finite with hi > lo");
    }
    std::vector<std::string> notes;
    if (h.non_finite)
        notes.push_back("note: " + plural(h.non_finite, "non-finite value") + " skipped");
    if (h.out_of_range) {
        notes.push_back("note: " + plural(h.out_of_range, "value") + " outside [" + fixed(h.lo, 3) +
                        ", " + fixed(h.hi, 3) + "] skipped");
    }
    if (h.counts.empty() || h.total() == 0) return no_data(o, notes);
    std::size_t peak = 0;
    for (auto c : h.counts) peak = std::max(peak, c);
    const Axis ax = make_axis(h.lo, h.hi, false, false, o.tick_precision, false);
    const bool fy = !std::isnan(o.y_min) && !std::isnan(o.y_max);
    const Axis ay =
        make_axis(fy ? o.y_min : 0.0, fy ? o.y_max : double(peak), false, !fy, -1, true);
    Svg svg(o);
    const Frame f = draw_frame(svg, o, ax, ay, 0, notes.size(), true);
    const double bw = (h.hi - h.lo) / double(h.counts.size());
    for (std::size_t b = 0; b < h.counts.size(); ++b) {
        if (!h.counts[b]) continue;
        const double x0 = f.sx(h.lo + bw * double(b)), x1 = f.sx(h.lo + bw * double(b + 1));
        const double y1 = f.sy(std::min(double(h.counts[b]), ay.hi));
        svg.rect(x0 + 0.5, y1, std::max(0.5, x1 - x0 - 1.0), f.bottom - y1, colour(0),
                 "[" + fixed(h.lo + bw * double(b), 3) + ", " +
                     fixed(h.lo + bw * double(b + 1), 3) + (b + 1 == h.counts.size() ? "]" : ")") +
                     ": " + std::to_string(h.counts[b]));
    }
    draw_notes(svg, notes, 8, o.height);
    return svg.finish();
}

std::string bar_chart_svg(const BarChart& c, const ChartOptions& o) {
    o.validate();
    if (c.values.size() != c.series.size()) {
        throw InvalidArgument("bar_chart_svg: " + std::to_string(c.values.size()) +
                              " value rows for " + std::to_string(c.series.size()) + " series");
    }
    double lo = 0, hi = 0;  // bars grow from 0, so 0 is always in range
    std::vector<std::string> skipped;
    std::size_t finite = 0;
    for (std::size_t s = 0; s < c.series.size(); ++s) {
        if (c.values[s].size() != c.groups.size()) {
            throw InvalidArgument("bar_chart_svg: series '" + c.series[s] + "' has " +
                                  std::to_string(c.values[s].size()) + " values for " +
                                  std::to_string(c.groups.size()) + " groups");
        }
        for (std::size_t g = 0; g < c.groups.size(); ++g) {
            const double v = c.values[s][g];
            if (!std::isfinite(v)) {
                skipped.push_back(c.series[s] + " / " + c.groups[g]);
                continue;
            }
            ++finite;
            lo = std::min(lo, v);
            hi = std::max(hi, v);
        }
    }
    std::vector<std::string> notes;
    if (!skipped.empty()) {
        std::string list;
        for (std::size_t k = 0; k < skipped.size() && k < 4; ++k)
            list += (k ? ", " : "") + skipped[k];
        if (skipped.size() > 4) list += ", ...";
        notes.push_back("note: " + plural(skipped.size(), "non-finite value") + " skipped (" +
                        list + ")");
    }
    if (!finite) return no_data(o, notes);
    const bool fy = !std::isnan(o.y_min) && !std::isnan(o.y_max);
    const Axis ay = make_axis(fy ? std::min(o.y_min, 0.0) : lo, fy ? std::max(o.y_max, 0.0) : hi,
                              !fy, !fy, o.tick_precision, false);
    const LegendLayout legend = layout_legend(c.series, o.width - 40.0);
    Svg svg(o);
    Axis ax;  // categorical: group g spans [g, g + 1)
    ax.lo = 0;
    ax.hi = double(std::max<std::size_t>(1, c.groups.size()));
    const Frame f = draw_frame(svg, o, ax, ay, legend.height, notes.size(), false);
    const double zero = f.sy(0.0);
    const double gw = (f.right - f.left) / ax.hi;
    const double bw = gw * 0.8 / double(std::max<std::size_t>(1, c.series.size()));
    const int value_decimals = o.tick_precision >= 0 ? o.tick_precision : 2;
    for (std::size_t g = 0; g < c.groups.size(); ++g) {
        const double g0 = f.left + gw * double(g) + gw * 0.1;
        svg.text(f.left + gw * (double(g) + 0.5), f.bottom + 16, c.groups[g], "middle");
        for (std::size_t s = 0; s < c.series.size(); ++s) {
            const double v = c.values[s][g];
            const double x = g0 + bw * double(s);
            if (!std::isfinite(v)) {
                svg.text(x + bw / 2, zero - 3, "n/a", "middle",
                         "font-size=\"10\" fill=\"#b00020\"");
                continue;
            }
            const double y = f.sy(std::clamp(v, ay.lo, ay.hi));
            const std::string label = (v > 0 ? "+" : "") + fixed(v, value_decimals);
            svg.rect(x + 1, std::min(y, zero), std::max(0.5, bw - 2), std::abs(zero - y), colour(s),
                     c.series[s] + " / " + c.groups[g] + ": " + label);
            svg.text(x + bw / 2, v >= 0 ? std::min(y, zero) - 3 : std::max(y, zero) + 11, label,
                     "middle", "font-size=\"10\"");
        }
    }
    svg.line(f.left, zero, f.right, zero, "#000000", 1.5);
    draw_legend(svg, legend, c.series, 20, legend_top(f, o));
    draw_notes(svg, notes, 8, o.height);
    return svg.finish();
}

}  // namespace gmf::evaluation
