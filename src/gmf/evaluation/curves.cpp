// SPDX-License-Identifier: MIT
#include "gmf/evaluation/curves.hpp"

#include <algorithm>
#include <cmath>
#include <utility>

#include "gmf/core/error.hpp"

namespace gmf::evaluation {

namespace {

std::vector<double> grid(const RecallCurveOptions& o, double hi, double protocol_threshold) {
    std::vector<double> t;
    for (int k = 0; k < o.steps; ++k) {
        // k == steps - 1 is hi itself, not lo + (steps - 1) * step with its round-off.
        t.push_back(k + 1 == o.steps ? hi : o.lo + (hi - o.lo) * double(k) / double(o.steps - 1));
    }
    if (o.include_protocol_threshold && protocol_threshold >= o.lo && protocol_threshold <= hi) {
        // A grid point that misses the threshold by round-off only (0.6 * 3 / 6) becomes it.
        auto near = std::find_if(t.begin(), t.end(), [&](double v) {
            return std::abs(v - protocol_threshold) <= 1e-9 * (hi - o.lo);
        });
        if (near != t.end()) {
            *near = protocol_threshold;
        } else {
            t.insert(std::upper_bound(t.begin(), t.end(), protocol_threshold), protocol_threshold);
        }
    }
    return t;
}

// recall(θ) = #{valid, fixed passes, err < θ} / n. Sorting the errors of the pairs that can pass
// makes every point one binary search, and monotone by construction.
RecallCurve curve(const std::vector<PairResult>& results, const std::vector<double>& thresholds,
                  double fixed_threshold, bool rotation) {
    RecallCurve c;
    c.thresholds = thresholds;
    c.fixed_threshold = fixed_threshold;
    c.pairs = results.size();
    std::vector<double> errors;
    for (const auto& r : results) {
        const double other = rotation ? r.translation_error_m : r.rotation_error_deg;
        const double err = rotation ? r.rotation_error_deg : r.translation_error_m;
        if (r.valid && other < fixed_threshold && !std::isnan(err)) errors.push_back(err);
    }
    std::sort(errors.begin(), errors.end());
    for (double t : thresholds) {
        const auto passed = std::lower_bound(errors.begin(), errors.end(), t) - errors.begin();
        c.recall.push_back(results.empty() ? 0.0 : double(passed) / double(results.size()));
    }
    return c;
}

double hi_or(const RecallCurveOptions& o, double fallback) {
    return std::isnan(o.hi) ? fallback : o.hi;
}

struct Field {
    const char* name;
    double (*get)(const Summary&);
    int better;  // +1 higher is better, -1 lower is better, 0 neither
};

const Field kFields[] = {
    {"RR", [](const Summary& s) { return s.rr * 100.0; }, +1},
    {"scene RR", [](const Summary& s) { return s.scene_rr * 100.0; }, +1},
    {"RE", [](const Summary& s) { return s.successes ? s.re_deg : std::nan(""); }, -1},
    {"TE", [](const Summary& s) { return s.successes ? s.te_m * 100.0 : std::nan(""); }, -1},
    {"IP", [](const Summary& s) { return s.ip * 100.0; }, +1},
    {"IR", [](const Summary& s) { return s.ir * 100.0; }, +1},
    {"F1", [](const Summary& s) { return s.f1 * 100.0; }, +1},
    {"inlier ratio", [](const Summary& s) { return s.input_inlier_ratio * 100.0; }, 0},
    {"time", [](const Summary& s) { return s.mean_time_ms; }, -1},
    {"correspondences", [](const Summary& s) { return s.mean_correspondences; }, 0},
    {"invalid", [](const Summary& s) { return double(s.invalid); }, -1},
};

}  // namespace

void RecallCurveOptions::validate() const {
    if (!std::isfinite(lo) || lo < 0) {
        throw InvalidArgument("RecallCurveOptions.lo = " + std::to_string(lo) +
                              ": must be finite and >= 0");
    }
    if (!std::isnan(hi) && !(std::isfinite(hi) && hi > lo)) {
        throw InvalidArgument("RecallCurveOptions.hi = " + std::to_string(hi) +
                              ": must be finite and > lo (" + std::to_string(lo) + "), or NaN");
    }
    if (steps < 2 || steps > 100000) {
        throw InvalidArgument("RecallCurveOptions.steps = " + std::to_string(steps) +
                              ": must be in [2, 100000]");
    }
}

RecallCurve recall_vs_rotation(const std::vector<PairResult>& results, const Protocol& p,
                               const RecallCurveOptions& o) {
    p.validate();
    o.validate();
    const double hi = hi_or(o, 15.0);
    if (!(hi > o.lo)) {
        throw InvalidArgument("recall_vs_rotation: default hi 15° is not above lo = " +
                              std::to_string(o.lo));
    }
    return curve(results, grid(o, hi, p.max_rotation_deg), p.max_translation_m, true);
}

RecallCurve recall_vs_translation(const std::vector<PairResult>& results, const Protocol& p,
                                  const RecallCurveOptions& o) {
    p.validate();
    o.validate();
    const double hi = hi_or(o, 2.0 * p.max_translation_m);
    if (!(hi > o.lo)) {
        throw InvalidArgument("recall_vs_translation: default hi " + std::to_string(hi) +
                              " m is not above lo = " + std::to_string(o.lo));
    }
    return curve(results, grid(o, hi, p.max_translation_m), p.max_rotation_deg, false);
}

Series recall_series(const RecallCurve& c, const std::string& name, double x_scale) {
    Series s;
    s.name = name;
    for (std::size_t k = 0; k < c.thresholds.size(); ++k) {
        s.x.push_back(c.thresholds[k] * x_scale);
        s.y.push_back(c.recall[k] * 100.0);
    }
    return s;
}

Histogram inlier_ratio_histogram(const std::vector<PairResult>& results, int bins) {
    std::vector<double> v;
    v.reserve(results.size());
    double top = 0.0;
    for (const auto& r : results) {
        v.push_back(r.input_inlier_ratio * 100.0);
        if (std::isfinite(v.back())) top = std::max(top, v.back());
    }
    // The smallest round range that holds every pair: FPFH ratios are a few percent, so a fixed
    // 0-100 % axis would put every pair in its first bar.
    double hi = 100.0;
    for (double c : {1.0, 2.0, 5.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 80.0}) {
        if (top <= c) {
            hi = c;
            break;
        }
    }
    return make_histogram(v, bins, 0.0, hi);
}

const std::vector<std::string>& summary_field_names() {
    static const std::vector<std::string> names = [] {
        std::vector<std::string> n;
        for (const auto& f : kFields) n.emplace_back(f.name);
        return n;
    }();
    return names;
}

int summary_field_better(const std::string& field) {
    for (const auto& f : kFields) {
        if (field == f.name) return f.better;
    }
    summary_field(Summary{}, field);  // throws, listing the known fields
    return 0;
}

double summary_field(const Summary& s, const std::string& field) {
    for (const auto& f : kFields) {
        if (field == f.name) return f.get(s);
    }
    std::string known;
    for (const auto& n : summary_field_names()) known += (known.empty() ? "" : ", ") + n;
    throw InvalidArgument("summary_field: unknown field '" + field + "' (known: " + known + ")");
}

std::vector<SummaryDelta> summary_deltas(const std::vector<MethodComparison>& comparisons,
                                         const std::vector<std::string>& fields) {
    std::vector<SummaryDelta> out;
    for (const auto& c : comparisons) {
        SummaryDelta d;
        d.method = c.method;
        d.fields = fields;
        for (const auto& f : fields) {
            const double w = summary_field(c.with_images, f);
            const double wo = summary_field(c.without_images, f);
            d.with_images.push_back(w);
            d.without_images.push_back(wo);
            d.delta.push_back(w - wo);  // NaN propagates: an undefined RE has no difference
        }
        out.push_back(std::move(d));
    }
    return out;
}

BarChart delta_chart(const std::vector<SummaryDelta>& deltas) {
    BarChart c;
    if (deltas.empty()) return c;
    for (const auto& f : deltas.front().fields) {
        // "ΔRE ↓ better": the direction that is an improvement, under each group.
        const int b = summary_field_better(f);
        c.groups.push_back("\xCE\x94" + f +
                           (b > 0 ? " \xE2\x86\x91 better" : b < 0 ? " \xE2\x86\x93 better" : ""));
    }
    for (const auto& d : deltas) {
        if (d.fields != deltas.front().fields || d.delta.size() != d.fields.size()) {
            throw InvalidArgument("delta_chart: method '" + d.method + "' has other fields than '" +
                                  deltas.front().method + "'");
        }
        c.series.push_back(d.method);
        c.values.push_back(d.delta);
    }
    return c;
}

}  // namespace gmf::evaluation
