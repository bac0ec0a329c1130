// SPDX-License-Identifier: MIT
// `gmf experiment NAME --data DATA --models DIR --out OUT` (issue 5 item 4): the paper's studies
// on any dataset in the fragment layout, each writing OUT/NAME.md (a table shaped like the
// paper's), OUT/NAME.json and a self-contained OUT/NAME.html with plots.
//   generalization  W vs Wo for every backbone with both models in DIR, next to RANSAC-50k
//   lighting        the GMF models under even / uneven brightness maps, four intervals
//   noise           the GMF models under random, salt and Gaussian image noise
// Models: DIR/<model>.pt (Wo) and DIR/<model>+gmf.pt (W), or run folders DIR/<model>/best.pt and
// DIR/<model>+gmf/best.pt. Every row is scored on the pairs whose two fragments have images, so W
// and Wo see the same pairs.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "commands.hpp"
#include "gmf/core/error.hpp"
#include "gmf/data/datasets/fragment_dataset.hpp"
#include "gmf/data/image_perturbation.hpp"
#include "gmf/correspondence/labels.hpp"
#include "gmf/evaluation/correspondence_render.hpp"
#include "gmf/evaluation/curves.hpp"
#include "gmf/evaluation/html_report.hpp"
#include "gmf/evaluation/plots.hpp"
#include "gmf/evaluation/report.hpp"
#include "gmf/geometry/fpfh.hpp"
#include "gmf/io/atomic_file.hpp"
#include "gmf/io/image.hpp"
#include "gmf/io/point_cloud_io.hpp"
#include "gmf/io/rgbd.hpp"
#include "gmf/pipeline/evaluate_dataset.hpp"
#include "learned_methods.hpp"

namespace gmf::app {

namespace {

namespace fs = std::filesystem;

struct ExperimentArgs {
    std::string name, data, models, out, split = "test", benchmark = "all";
    std::vector<std::string> backbones = {"pointdsc", "pointcn", "3dregnet", "dgr"};
    std::size_t max_pairs = 0;
    int ransac_iterations = 50000;
    int threads = 2;
    bool quiet = false;
};

// One benchmark of the data to run on.
struct ExperimentSet {
    fs::path root;
    std::string benchmark;
};

// --data: a prepared cache (prepared.json), a `gmf synth` root (its --split) or a layout root.
std::vector<ExperimentSet> experiment_sets(const ExperimentArgs& a) {
    std::vector<ExperimentSet> sets;
    const fs::path data = a.data;
    if (fs::exists(data / "prepared.json")) {
        const auto m = nlohmann::json::parse(io::read_file(data / "prepared.json"));
        for (const auto& s : m.at("sets")) {
            const std::string label = s.at("label").get<std::string>();
            // A synth cache holds train/val/test: only the requested split is scored.
            if ((label == "train" || label == "val" || label == "test") && label != a.split) continue;
            sets.push_back({s.at("root").get<std::string>(), s.at("benchmark").get<std::string>()});
        }
    } else {
        const fs::path root = data::resolve_split(data, a.split);
        const auto benches = a.benchmark == "all" ? data::FragmentDataset::benchmarks(root)
                                                  : std::vector<std::string>{a.benchmark};
        for (const auto& b : benches) sets.push_back({root, b});
    }
    if (a.benchmark != "all") {
        std::vector<ExperimentSet> kept;
        for (const auto& s : sets) {
            if (s.benchmark == a.benchmark) kept.push_back(s);
        }
        sets = kept;
    }
    if (sets.empty()) throw IoError(a.data + ": no benchmark to evaluate (split '" + a.split + "')");
    return sets;
}

// KITTI's thresholds for the KITTI benchmark, 3DMatch's for every other (spec §6).
evaluation::Protocol experiment_protocol(const std::string& benchmark) {
    return evaluation::Protocol::for_dataset(benchmark == "KITTI" ? "KITTI" : "3DMatch");
}

// DIR/<name>.pt or DIR/<name>/best.pt; empty when neither exists.
fs::path experiment_model(const fs::path& dir, const std::string& name) {
    if (fs::exists(dir / (name + ".pt"))) return dir / (name + ".pt");
    if (fs::exists(dir / name / "best.pt")) return dir / name / "best.pt";
    return {};
}

struct ExperimentRow {
    std::string label;      // e.g. "pointdsc+gmf / 3DMatch"
    std::string method;     // e.g. "pointdsc"
    std::string condition;  // "W", "Wo", a perturbation, or "" for baselines
    std::string benchmark;
    pipeline::EvaluateResult result;
};

pipeline::EvaluateResult experiment_evaluate(const ExperimentArgs& a, const ExperimentSet& set,
                                             const std::string& method, const fs::path& weights,
                                             const data::ImagePerturbation& perturbation = {}) {
    pipeline::EvaluateOptions eo;
    eo.registration.method = method;
    eo.registration.ransac.max_iterations = a.ransac_iterations;
    if (!weights.empty()) {
        LearnedFlags lf;
        lf.weights = weights.string();
        lf.threads = a.threads;
        bind_learned_method(eo.registration, lf);
    }
    eo.protocol = experiment_protocol(set.benchmark);
    eo.progress = !a.quiet;
    eo.view_perturbation = perturbation;
    data::FragmentDatasetOptions fo;
    fo.benchmark = set.benchmark;
    fo.max_pairs = a.max_pairs;
    fo.with_images_only = true;
    const data::FragmentDataset ds(set.root, fo);
    return pipeline::evaluate_dataset(ds, eo);
}

// One pair drawn for a person: its putative correspondences over the two images (fragments are
// expressed in their image's camera, so K alone projects them) and in 3-D after the ground-truth
// transform, inliers green and outliers red by the ground truth. Written as PNGs and added to the
// report; a pair without images or intrinsics gets the 3-D view only.
void experiment_render_pair(const ExperimentArgs& a, const ExperimentSet& set,
                            evaluation::HtmlReport* html) {
    data::FragmentDatasetOptions fo;
    fo.benchmark = set.benchmark;
    fo.max_pairs = 1;
    fo.with_images_only = true;
    const data::FragmentDataset ds(set.root, fo);
    if (ds.pairs().empty()) return;
    const data::FragmentPair& p = ds.pairs().front();
    const PointCloud src = io::read_point_cloud(p.src_cloud), tgt = io::read_point_cloud(p.tgt_cloud);
    pipeline::RegisterOptions ro;
    const Correspondences c = pipeline::match_keypoints(geometry::fpfh_keypoints(src, ro.fpfh),
                                                        geometry::fpfh_keypoints(tgt, ro.fpfh), ro);
    const double tau = experiment_protocol(set.benchmark).inlier_threshold_m;
    const auto labels = correspondence::inlier_labels(c, p.T_gt, tau);
    const std::string what = p.scene + " (" + std::to_string(p.i) + ", " + std::to_string(p.j) +
                             "), " + std::to_string(c.size()) + " correspondences, " +
                             std::to_string(std::count(labels.begin(), labels.end(), 1)) +
                             " inliers (ground truth)";
    html->section("A pair: " + p.scene + " (" + std::to_string(p.i) + ", " + std::to_string(p.j) + ")");
    const fs::path intr = p.src_cloud.parent_path() / "camera-intrinsics.txt";
    if (fs::exists(intr) && !p.src_image.empty() && !p.tgt_image.empty()) {
        const ColorImage si = io::read_color_image(p.src_image), ti = io::read_color_image(p.tgt_image);
        evaluation::CameraView sv, tv;
        sv.K = io::read_intrinsics(intr, si.width, si.height);
        tv.K = io::read_intrinsics(intr, ti.width, ti.height);
        evaluation::Render2DOptions o2;
        o2.lines.max_lines = 150;
        const auto r = evaluation::render_correspondences_2d(si, sv, ti, tv, c, labels, o2);
        io::write_png(fs::path(a.out) / (a.name + "_pair_2d.png"), r.image);
        html->image(r.image, "correspondences over the two images",
                    what + "; source image left, target right", 900);
    }
    evaluation::Render3DOptions o3;
    o3.lines.max_lines = 150;
    o3.separation = 0.6;
    const auto r3 = evaluation::render_correspondences_3d(src, tgt, p.T_gt, c, labels, o3);
    io::write_png(fs::path(a.out) / (a.name + "_pair_3d.png"), r3.image);
    html->image(r3.image, "correspondences in 3-D",
                what + "; source (orange) after the ground-truth transform, shifted aside; target blue",
                900);
}

void experiment_write(const ExperimentArgs& a, const std::vector<ExperimentSet>& sets,
                      const std::vector<ExperimentRow>& rows,
                      const std::vector<evaluation::MethodComparison>& comparisons,
                      const std::string& intro) {
    const fs::path out = a.out;
    fs::create_directories(out);
    std::vector<evaluation::ReportRow> report;
    for (const auto& r : rows) report.push_back({r.label, r.result.summary});
    std::string md = "# " + a.name + "\n\n" + intro + "\n\n" + evaluation::markdown_table(report);
    std::vector<evaluation::SummaryDelta> deltas;
    if (!comparisons.empty()) {
        deltas = evaluation::summary_deltas(comparisons, {"RR", "RE", "TE", "IP", "IR", "F1"});
        md += "\n| W − Wo | ΔRR | ΔRE | ΔTE | ΔIP | ΔIR | ΔF1 |\n|---|---:|---:|---:|---:|---:|---:|\n";
        for (const auto& d : deltas) {
            md += "| " + d.method;
            for (double v : d.delta) {
                char buf[32];
                std::snprintf(buf, sizeof buf, std::isfinite(v) ? " | %+.2f" : " | -", v);
                md += buf;
            }
            md += " |\n";
        }
    }
    std::printf("%s", md.c_str());
    io::write_file_atomic(out / (a.name + ".md"), md);

    nlohmann::json j = {{"experiment", a.name}, {"data", a.data}, {"rows", nlohmann::json::array()}};
    for (const auto& r : rows) {
        nlohmann::json row = evaluation::summary_json(r.result.summary);
        row["label"] = r.label;
        row["method"] = r.method;
        row["condition"] = r.condition;
        row["benchmark"] = r.benchmark;
        nlohmann::json pairs = nlohmann::json::array();
        for (const auto& p : r.result.pairs) pairs.push_back(evaluation::pair_json(p));
        row["per_pair"] = pairs;
        j["rows"].push_back(row);
    }
    io::write_file_atomic(out / (a.name + ".json"), j.dump(2) + "\n");

    evaluation::HtmlReport html("gmf experiment " + a.name);
    html.section("Summary");
    html.paragraph(intro);
    html.table(evaluation::summary_table(report));
    if (!deltas.empty()) {
        html.section("W − Wo");
        html.table(evaluation::delta_table(deltas));
        html.svg(evaluation::bar_chart_svg(evaluation::delta_chart(deltas)));
    }
    html.section("Registration recall against the thresholds");
    std::map<std::string, std::vector<evaluation::Series>> rot, trans;
    for (const auto& r : rows) {
        const auto p = experiment_protocol(r.benchmark);
        const std::string name = r.label.substr(0, r.label.find(" / "));
        rot[r.benchmark].push_back(
            evaluation::recall_series(evaluation::recall_vs_rotation(r.result.pairs, p), name));
        trans[r.benchmark].push_back(evaluation::recall_series(
            evaluation::recall_vs_translation(r.result.pairs, p), name, 100.0));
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
    if (!rows.empty()) {
        html.section("Input inlier ratio");
        evaluation::ChartOptions co;
        co.title = "pairs by FPFH inlier ratio (" + rows.front().benchmark + ")";
        co.x_label = "inlier ratio [%]";
        co.y_label = "pairs";
        html.svg(evaluation::histogram_svg(evaluation::inlier_ratio_histogram(rows.front().result.pairs),
                                           co));
    }
    experiment_render_pair(a, sets.front(), &html);
    html.write(out / (a.name + ".html"));
    std::fprintf(stderr, "gmf experiment: wrote %s.{md,json,html} in %s\n", a.name.c_str(),
                 out.string().c_str());
}

void run_generalization(const ExperimentArgs& a) {
    const auto sets = experiment_sets(a);
    std::vector<ExperimentRow> rows;
    std::vector<evaluation::MethodComparison> comparisons;
    for (const auto& set : sets) {
        rows.push_back({"ransac-" + std::to_string(a.ransac_iterations / 1000) + "k / " + set.benchmark,
                        "ransac", "", set.benchmark, experiment_evaluate(a, set, "ransac", {})});
    }
    std::size_t found = 0;
    for (const auto& m : a.backbones) {
        const fs::path wo = experiment_model(a.models, m), w = experiment_model(a.models, m + "+gmf");
        if (wo.empty() || w.empty()) {
            std::fprintf(stderr, "gmf experiment: %s: %s missing in %s; skipped\n", m.c_str(),
                         wo.empty() ? (m + ".pt").c_str() : (m + "+gmf.pt").c_str(),
                         a.models.c_str());
            continue;
        }
        ++found;
        for (const auto& set : sets) {
            ExperimentRow r_wo{m + " / " + set.benchmark, m, "Wo", set.benchmark,
                               experiment_evaluate(a, set, m, wo)};
            ExperimentRow r_w{m + "+gmf / " + set.benchmark, m, "W", set.benchmark,
                              experiment_evaluate(a, set, m, w)};
            comparisons.push_back({m + " / " + set.benchmark, r_w.result.summary, r_wo.result.summary});
            rows.push_back(std::move(r_wo));
            rows.push_back(std::move(r_w));
        }
    }
    if (found == 0) {
        throw IoError(a.models + ": no backbone has both <model>.pt and <model>+gmf.pt (or run "
                      "folders <model>/best.pt, <model>+gmf/best.pt)");
    }
    experiment_write(a, sets, rows, comparisons,
                     "W (with GMF) vs Wo (the plain backbone) on the pairs with two images, next to "
                     "RANSAC on the same correspondences (paper Table 2).");
}

// lighting / noise: every GMF model of DIR under each perturbation of one view (the target's).
void run_robustness(const ExperimentArgs& a, const std::vector<std::string>& specs,
                    const std::string& intro) {
    const auto sets = experiment_sets(a);
    std::vector<ExperimentRow> rows;
    std::size_t found = 0;
    for (const auto& m : a.backbones) {
        const fs::path w = experiment_model(a.models, m + "+gmf");
        if (w.empty()) continue;
        ++found;
        for (const auto& set : sets) {
            rows.push_back({m + "+gmf [none] / " + set.benchmark, m, "none", set.benchmark,
                            experiment_evaluate(a, set, m, w)});
            for (const auto& spec : specs) {
                const auto p = data::ImagePerturbation::parse(spec);
                rows.push_back({m + "+gmf [" + p.to_string() + "] / " + set.benchmark, m,
                                p.to_string(), set.benchmark, experiment_evaluate(a, set, m, w, p)});
            }
        }
    }
    if (found == 0) throw IoError(a.models + ": no <model>+gmf.pt (or <model>+gmf/best.pt) model");
    experiment_write(a, sets, rows, {}, intro);
}

}  // namespace

void add_experiment(CLI::App& app) {
    auto a = std::make_shared<ExperimentArgs>();
    auto* cmd = app.add_subcommand(
        "experiment",
        "run one of the paper's studies on a dataset and write NAME.md, NAME.json and NAME.html "
        "(docs/experiments.md)");
    cmd->add_option("name", a->name, "generalization, lighting or noise")
        ->required()
        ->check(CLI::IsMember({"generalization", "lighting", "noise"}));
    cmd->add_option("--data", a->data,
                    "a `gmf prepare` cache, a `gmf synth` root or a folder in the fragment layout")
        ->required();
    cmd->add_option("--models", a->models,
                    "folder of <model>.pt and <model>+gmf.pt (or <model>/best.pt run folders)")
        ->required();
    cmd->add_option("--out", a->out, "output folder (created)")->required();
    cmd->add_option("--split", a->split, "split of a `gmf synth` root or cache")->capture_default_str();
    cmd->add_option("--benchmark", a->benchmark, "3DMatch, 3DLoMatch, KITTI or all")
        ->capture_default_str();
    cmd->add_option("--backbones", a->backbones, "backbones to look for in --models")
        ->capture_default_str();
    cmd->add_option("--max-pairs", a->max_pairs, "at most this many pairs per benchmark (0 = all)")
        ->capture_default_str();
    cmd->add_option("--ransac-iterations", a->ransac_iterations, "the RANSAC baseline's iterations")
        ->capture_default_str();
    cmd->add_option("--threads", a->threads, "LibTorch threads")->capture_default_str();
    cmd->add_flag("--quiet", a->quiet, "no progress output");
    cmd->callback([a] {
        if (a->name == "generalization") {
            run_generalization(*a);
        } else if (a->name == "lighting") {
            // Paper Table 5: factors drawn from four intervals, one view of each pair.
            std::vector<std::string> specs;
            for (const char* kind : {"even", "uneven"}) {
                for (const char* range : {"0.3-1.8", "0.5-1.5", "0.75-1.25", "0.9-1.1"}) {
                    specs.push_back(std::string(kind) + ":" + range);
                }
            }
            run_robustness(*a, specs,
                           "GMF models with the target view's brightness scaled by an even or "
                           "uneven (gradient) map, factors from each interval (paper Table 5).");
        } else {
            run_robustness(*a, {"random", "salt", "gaussian"},
                           "GMF models with random, salt or Gaussian noise on the target view "
                           "(paper Table 6).");
        }
    });
}

}  // namespace gmf::app
