// SPDX-License-Identifier: MIT
#include "gmf/experiments/report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>

#include "gmf/core/error.hpp"
#include "gmf/evaluation/correspondence_render.hpp"
#include "gmf/evaluation/plots.hpp"
#include "gmf/evaluation/report.hpp"
#include "gmf/experiments/experiment_sets.hpp"
#include "gmf/io/atomic_file.hpp"
#include "gmf/io/image.hpp"
#include "gmf/io/point_cloud_io.hpp"
#include "gmf/io/rgbd.hpp"

namespace gmf::experiments {

namespace {

namespace fs = std::filesystem;
using evaluation::Rgb;

// "pointdsc+gmf / 3DMatch" -> "pointdsc+gmf": the pair section is of one benchmark.
std::string short_label(const std::string& label) { return label.substr(0, label.find(" / ")); }

std::string hex(const Rgb& c) {
    char b[8];
    std::snprintf(b, sizeof b, "#%02x%02x%02x", c[0], c[1], c[2]);
    return b;
}

// A one-line key of coloured swatches, as SVG (the PNG pictures carry no legend of their own).
std::string swatch_legend_svg(const std::vector<std::pair<std::string, Rgb>>& entries) {
    double x = 4;
    std::string body;
    for (const auto& [label, c] : entries) {
        body += "<rect x=\"" + evaluation::fixed(x, 1) +
                "\" y=\"5\" width=\"22\" height=\"6\" fill=\"" + hex(c) + "\"/>";
        body += "<text x=\"" + evaluation::fixed(x + 28, 1) + "\" y=\"12\">" +
                evaluation::escape_xml(label) + "</text>";
        x += 40 + 6.8 * double(label.size());
    }
    return "<svg width=\"" + evaluation::fixed(x, 0) +
           "\" height=\"18\" font-family=\"sans-serif\" font-size=\"12\">" + body + "</svg>";
}

// The weight colour map from 0 to 1 with its ends labelled.
std::string colorbar_svg(const std::string& title) {
    std::string body;
    const int steps = 50;
    for (int k = 0; k < steps; ++k) {
        body += "<rect x=\"" + std::to_string(60 + 4 * k) + "\" y=\"4\" width=\"4\" height=\"10\" fill=\"" +
                hex(evaluation::weight_color((k + 0.5) / steps)) + "\"/>";
    }
    return "<svg width=\"" + std::to_string(60 + 4 * steps + 20 + int(7 * title.size())) +
           "\" height=\"18\" font-family=\"sans-serif\" font-size=\"12\">"
           "<text x=\"4\" y=\"13\">weight 0</text>" + body + "<text x=\"" +
           std::to_string(64 + 4 * steps) + "\" y=\"13\">1 " + evaluation::escape_xml(title) +
           "</text></svg>";
}

std::string with_commas(std::size_t n) {
    std::string s = std::to_string(n);
    for (int p = int(s.size()) - 3; p > 0; p -= 3) s.insert(std::size_t(p), ",");
    return s;
}

// The rows whose first detailed pair is the report's drawn pair: the first benchmark's.
struct DrawnMethod {
    std::string name;
    const pipeline::PairDetail* detail;
};

std::vector<DrawnMethod> drawn_methods(const ExperimentReport& r) {
    std::vector<DrawnMethod> out;
    const pipeline::PairDetail* first = nullptr;
    for (const auto& row : r.rows) {
        if (row.result.details.empty()) continue;
        const auto& d = row.result.details.front();
        if (!first) first = &d;
        if (d.pair.scene == first->pair.scene && d.pair.i == first->pair.i &&
            d.pair.j == first->pair.j && d.pair.src_cloud == first->pair.src_cloud &&
            d.correspondences.size() == first->correspondences.size()) {
            out.push_back({short_label(row.label), &d});
        }
    }
    return out;
}

// What a method says about each correspondence: a learned method's inlier probability, a classical
// one's 0/1 inlier set, nothing (NaN, grey) when it gave neither.
std::vector<double> weights_of(const estimators::RegistrationResult& e, std::size_t n) {
    if (e.inlier_probability.size() == n) return e.inlier_probability;
    std::vector<double> w(n, std::nan(""));
    if (e.inlier_mask.size() == n) {
        for (std::size_t k = 0; k < n; ++k) w[k] = e.inlier_mask[k] ? 1.0 : 0.0;
    }
    return w;
}

std::string alignment_note(const DrawnMethod& m, const evaluation::Protocol& p) {
    const auto& e = m.detail->estimate;
    if (!e.valid) return m.name + ": no transform (" + e.reason + ")";
    evaluation::PairResult r;
    r.valid = true;
    r.T_tgt_src = e.T_tgt_src;
    r.T_gt = m.detail->pair.T_gt;
    evaluation::score_pair(r, p);
    return m.name + ": RE " + evaluation::fixed(r.rotation_error_deg, 2) + "°, TE " +
           evaluation::fixed(r.translation_error_m * 100, 1) + " cm, " +
           (r.success ? "registered" : "failed");
}

// One pair drawn for a person (see the header). Writes the ground-truth pictures as PNGs into
// png_dir too when it is given.
void add_pair(evaluation::HtmlReport& html, const ExperimentReport& r, const ReportOptions& o,
              const fs::path& png_dir) {
    const std::vector<DrawnMethod> methods = drawn_methods(r);
    if (methods.empty()) return;
    const pipeline::PairDetail& d = *methods.front().detail;
    const data::FragmentPair& p = d.pair;
    const Correspondences& c = d.correspondences;
    const std::vector<std::uint8_t>& labels = d.labels;
    const evaluation::Protocol protocol = experiment_protocol(r.rows.front().benchmark);
    const PointCloud src = io::read_point_cloud(p.src_cloud), tgt = io::read_point_cloud(p.tgt_cloud);
    const std::size_t inliers = std::size_t(std::count(labels.begin(), labels.end(), 1));
    const std::string pair_name = p.scene + " (" + std::to_string(p.i) + ", " + std::to_string(p.j) + ")";

    html.section("A pair: " + pair_name);
    html.paragraph(with_commas(c.size()) + " putative correspondences, " + with_commas(inliers) +
                   " of them inliers by the ground truth (within " +
                   evaluation::fixed(protocol.inlier_threshold_m * 100, 0) +
                   " cm after the ground-truth transform): an inlier ratio of " +
                   evaluation::fixed(c.empty() ? 0.0 : 100.0 * double(inliers) / double(c.size()), 1) +
                   " %. Pictures draw a random sample balanced between inliers and outliers, the "
                   "same lines in each, so that the few inliers of a hard pair stay visible.");

    evaluation::LineStyle lines;
    lines.max_lines = o.max_lines;
    lines.balance_classes = true;
    const auto drawn_text = [&](const evaluation::CorrespondenceRender& render) {
        return "draws " + with_commas(render.inliers_drawn) + " of " + with_commas(inliers) +
               " inliers and " + with_commas(render.outliers_drawn) + " of " +
               with_commas(c.size() - inliers) + " outliers";
    };

    html.section("Correspondences by the ground truth", 3);
    html.svg(swatch_legend_svg({{"inlier", lines.inlier_color}, {"outlier", lines.outlier_color}}));
    const fs::path intrinsics = p.src_cloud.parent_path() / "camera-intrinsics.txt";
    if (fs::exists(intrinsics) && !p.src_image.empty() && !p.tgt_image.empty()) {
        const ColorImage si = io::read_color_image(p.src_image), ti = io::read_color_image(p.tgt_image);
        evaluation::CameraView sv, tv;
        sv.K = io::read_intrinsics(intrinsics, si.width, si.height);
        tv.K = io::read_intrinsics(intrinsics, ti.width, ti.height);
        evaluation::Render2DOptions o2;
        o2.lines = lines;
        const auto r2 = evaluation::render_correspondences_2d(si, sv, ti, tv, c, labels, o2);
        if (!png_dir.empty()) io::write_png(png_dir / (r.name + "_pair_2d.png"), r2.image);
        html.image(r2.image, "correspondences over the two images",
                   "Over the two photos (source left, target right): " + drawn_text(r2) +
                       " (others fall outside a photo or behind its camera).",
                   900);
    }
    evaluation::Render3DOptions o3;
    o3.lines = lines;
    o3.separation = 0.6;
    const auto r3 = evaluation::render_correspondences_3d(src, tgt, p.T_gt, c, labels, o3);
    if (!png_dir.empty()) io::write_png(png_dir / (r.name + "_pair_3d.png"), r3.image);
    html.image(r3.image, "correspondences in 3-D",
               "In 3-D: the source (orange) after the ground-truth transform, shifted aside, and the "
               "target (blue); " + drawn_text(r3) + ".",
               900);

    html.section("Correspondences by each method's weight", 3);
    html.svg(colorbar_svg("(grey: no weight)"));
    html.paragraph("The same lines, coloured by what each method said of them: a learned method's "
                   "inlier probability, a classical method's inlier set (0 or 1). A good method "
                   "colours the ground truth's inliers yellow and its outliers purple.");
    evaluation::Render3DOptions thumb = o3;
    thumb.width = o.thumbnail_width;
    thumb.height = o.thumbnail_width * 3 / 4;
    thumb.max_points = 60000;
    for (const auto& m : methods) {
        const auto w = weights_of(m.detail->estimate, c.size());
        thumb.lines.line_colors.clear();
        for (double v : w) thumb.lines.line_colors.push_back(evaluation::weight_color(v));
        const auto rw = evaluation::render_correspondences_3d(src, tgt, p.T_gt, c, labels, thumb);
        double in_mean = 0, out_mean = 0;
        std::size_t in_n = 0, out_n = 0;
        for (std::size_t k = 0; k < c.size(); ++k) {
            if (!std::isfinite(w[k])) continue;
            (labels[k] ? in_mean : out_mean) += w[k];
            ++(labels[k] ? in_n : out_n);
        }
        const auto mean_of = [](double sum, std::size_t n) {
            return n ? evaluation::fixed(sum / double(n), 2) : std::string("-");
        };
        // The AUC says whether the weights rank the inliers first (0.5: no better than chance).
        const double auc = evaluation::ranking_auc(w, labels);
        const std::string mean =
            in_n + out_n == 0
                ? "no weights"
                : "mean weight of inliers " + mean_of(in_mean, in_n) + ", of outliers " +
                      mean_of(out_mean, out_n) +
                      (std::isfinite(auc) ? ", AUC " + evaluation::fixed(auc, 2) : std::string());
        html.image(rw.image, m.name + ": correspondences by weight", m.name + ": " + mean,
                   o.thumbnail_width);
    }

    html.section("Each method's alignment", 3);
    html.paragraph("The source (orange) placed by each method's estimate over the target (blue), "
                   "beside the ground truth.");
    evaluation::Render3DOptions align = thumb;
    align.lines.line_colors.clear();
    align.separation = 0.0;  // overlaid: a good estimate looks like the ground truth
    const Correspondences none;
    const auto ra = evaluation::render_correspondences_3d(src, tgt, p.T_gt, none, {}, align);
    html.image(ra.image, "ground-truth alignment", "ground truth", o.thumbnail_width);
    for (const auto& m : methods) {
        const Eigen::Matrix4d T = m.detail->estimate.valid ? m.detail->estimate.T_tgt_src
                                                            : Eigen::Matrix4d::Identity();
        const auto rm = evaluation::render_correspondences_3d(src, tgt, T, none, {}, align);
        html.image(rm.image, m.name + ": alignment", alignment_note(m, protocol) +
                                                         (m.detail->estimate.valid ? "" : "; drawn at the identity"),
                   o.thumbnail_width);
    }

    html.section("3-D view", 3);
    std::vector<evaluation::ViewerPose> poses = {{"ground truth", p.T_gt, "ground truth"}};
    for (const auto& m : methods) {
        if (m.detail->estimate.valid) {
            poses.push_back({m.name, m.detail->estimate.T_tgt_src, alignment_note(m, protocol)});
        }
    }
    html.viewer(src, tgt, poses,
                "Source orange, target blue. Drag to turn, shift-drag or right-drag to move, the "
                "wheel to zoom, double-click to reset; the buttons place the source by each "
                "method's estimate.",
                o.viewer);
}

void add_deltas(evaluation::HtmlReport& html, const ExperimentReport& r) {
    html.section("W − Wo");
    html.table(evaluation::delta_table(
        evaluation::summary_deltas(r.comparisons, {"RR", "RE", "TE", "IP", "IR", "F1"})));
    // Two charts, as the fields have two units and two directions: percentage points where higher
    // is better, and errors where lower is.
    evaluation::ChartOptions co;
    co.width = 720;
    co.title = "W − Wo in percentage points: higher is better";
    co.y_label = "Δ [pp]";
    html.svg(evaluation::bar_chart_svg(
        evaluation::delta_chart(evaluation::summary_deltas(r.comparisons, {"RR", "IP", "IR", "F1"})),
        co));
    co.title = "W − Wo in registration error: lower is better";
    co.y_label = "ΔRE [deg], ΔTE [cm]";
    html.svg(evaluation::bar_chart_svg(
        evaluation::delta_chart(evaluation::summary_deltas(r.comparisons, {"RE", "TE"})), co));
}

void add_curves(evaluation::HtmlReport& html, const ExperimentReport& r) {
    html.section("Registration recall against the thresholds");
    std::map<std::string, std::vector<evaluation::Series>> rot, trans;
    for (const auto& row : r.rows) {
        const auto p = experiment_protocol(row.benchmark);
        rot[row.benchmark].push_back(evaluation::recall_series(
            evaluation::recall_vs_rotation(row.result.pairs, p), short_label(row.label)));
        trans[row.benchmark].push_back(evaluation::recall_series(
            evaluation::recall_vs_translation(row.result.pairs, p), short_label(row.label), 100.0));
    }
    for (const auto& [bench, series] : rot) {
        evaluation::ChartOptions co;
        co.title = bench + ": RR vs rotation threshold";
        co.x_label = "RE threshold [deg]";
        co.y_label = "RR [%]";
        co.y_min = 0;
        co.y_max = 100;
        html.svg(evaluation::line_chart_svg(series, co));
        co.title = bench + ": RR vs translation threshold";
        co.x_label = "TE threshold [cm]";
        html.svg(evaluation::line_chart_svg(trans[bench], co));
    }
}

// One histogram per benchmark, of its pairs' putative correspondences (every row of a benchmark
// sees the same ones, so its first row stands for all).
void add_inlier_ratios(evaluation::HtmlReport& html, const ExperimentReport& r) {
    html.section("Input inlier ratio");
    std::vector<std::string> done;
    for (const auto& row : r.rows) {
        if (std::find(done.begin(), done.end(), row.benchmark) != done.end()) continue;
        done.push_back(row.benchmark);
        const auto h = evaluation::inlier_ratio_histogram(row.result.pairs, 20);
        evaluation::ChartOptions co;
        co.title = row.benchmark + ": " + with_commas(h.total()) + " pairs by their inlier ratio";
        co.x_label = "inlier ratio of the putative correspondences [%]";
        co.y_label = "pairs";
        html.svg(evaluation::histogram_svg(h, co));
    }
}

evaluation::HtmlReport build_html(const ExperimentReport& r, const ReportOptions& o,
                                  const fs::path& png_dir) {
    o.validate();
    std::vector<evaluation::ReportRow> summary;
    for (const auto& row : r.rows) summary.push_back({row.label, row.result.summary});
    evaluation::HtmlReport html("gmf experiment " + r.name);
    html.section("Summary");
    html.paragraph(r.intro + r.settings);
    html.table(evaluation::summary_table(summary));
    if (!r.comparisons.empty()) add_deltas(html, r);
    if (!r.rows.empty()) {
        add_curves(html, r);
        add_inlier_ratios(html, r);
    }
    add_pair(html, r, o, png_dir);
    return html;
}

}  // namespace

void ReportOptions::validate() const {
    require(max_lines >= 2, "ReportOptions.max_lines = ", max_lines, ": must be >= 2");
    require(thumbnail_width >= 160 && thumbnail_width <= 2000, "ReportOptions.thumbnail_width = ",
            thumbnail_width, ": must be in [160, 2000]");
    viewer.validate();
}

std::string report_markdown(const ExperimentReport& r) {
    std::vector<evaluation::ReportRow> summary;
    for (const auto& row : r.rows) summary.push_back({row.label, row.result.summary});
    std::string md = "# " + r.name + "\n\n" + r.intro + r.settings + "\n\n" +
                     evaluation::markdown_table(summary);
    if (r.comparisons.empty()) return md;
    md += "\n| W − Wo | ΔRR | ΔRE | ΔTE | ΔIP | ΔIR | ΔF1 |\n|---|---:|---:|---:|---:|---:|---:|\n";
    for (const auto& d :
         evaluation::summary_deltas(r.comparisons, {"RR", "RE", "TE", "IP", "IR", "F1"})) {
        md += "| " + d.method;
        for (double v : d.delta) {
            char buf[32];
            std::snprintf(buf, sizeof buf, std::isfinite(v) ? " | %+.2f" : " | -", v);
            md += buf;
        }
        md += " |\n";
    }
    return md;
}

nlohmann::json report_json(const ExperimentReport& r) {
    nlohmann::json j = {{"experiment", r.name},
                        {"data", r.data},
                        {"settings", r.settings_json},
                        {"rows", nlohmann::json::array()}};
    for (const auto& row : r.rows) {
        nlohmann::json out = evaluation::summary_json(row.result.summary);
        out["label"] = row.label;
        out["method"] = row.method;
        out["condition"] = row.condition;
        out["benchmark"] = row.benchmark;
        nlohmann::json pairs = nlohmann::json::array();
        for (const auto& p : row.result.pairs) pairs.push_back(evaluation::pair_json(p));
        out["per_pair"] = pairs;
        j["rows"].push_back(out);
    }
    return j;
}

evaluation::HtmlReport report_html(const ExperimentReport& r, const ReportOptions& o) {
    return build_html(r, o, {});
}

void write_report(const ExperimentReport& r, const fs::path& out, const ReportOptions& o) {
    fs::create_directories(out);
    io::write_file_atomic(out / (r.name + ".md"), report_markdown(r));
    io::write_file_atomic(out / (r.name + ".json"), report_json(r).dump(2) + "\n");
    build_html(r, o, out).write(out / (r.name + ".html"));
}

}  // namespace gmf::experiments
