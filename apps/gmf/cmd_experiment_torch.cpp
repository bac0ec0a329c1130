// SPDX-License-Identifier: MIT
// `gmf experiment NAME --data DATA [--models DIR] --out OUT` (issue 5 item 4): the paper's studies
// on any dataset in the fragment layout, each writing OUT/NAME.md (a table shaped like the
// paper's), OUT/NAME.json and a self-contained OUT/NAME.html with plots.
//   generalization  W vs Wo for every backbone (DGR with and without its safeguard), next to
//                   RANSAC (paper Table 2)
//   losses          the study backbone trained with BCE, BCE+SM, BCE+T, W vs Wo (paper Table 4)
//   lighting        the GMF models under even / uneven brightness maps, four intervals (Table 5)
//   noise           the GMF models under random, salt and Gaussian image noise (Table 6)
//   ablation        GMF without Fusion-1, without LCPE, without Fusion-2, the two
//                   concatenation baselines (Table 7), and the beyond-the-paper variants
//   timing          each GMF component and the whole forward, plain vs GMF (Table 1)
// Models: DIR/<name>.pt or a run folder DIR/<name>/best.pt, where <name> is <model> (Wo),
// <model>+gmf (W), and for the studies e.g. pointdsc-bce, pointdsc+gmf-no-lcpe (docs/experiments.md);
// without --models, the models shipped with gmf. `--train` trains a missing one on the train/val
// splits of --train-data within the --train-* budget, into OUT/models/<name>/. Every row is
// scored on the pairs whose two fragments have images, so W and Wo see the same pairs; the
// descriptors of a fragment are computed once for all rows.
#include <CLI/CLI.hpp>
#include <thread>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "commands.hpp"
#include "gmf/core/error.hpp"
#include "gmf/core/rng.hpp"
#include "gmf/data/datasets/fragment_dataset.hpp"
#include "gmf/data/datasets/prepared_manifest.hpp"
#include "gmf/data/image_perturbation.hpp"
#include "gmf/correspondence/labels.hpp"
#include "gmf/evaluation/curves.hpp"
#include "gmf/evaluation/html_report.hpp"
#include "gmf/evaluation/plots.hpp"
#include "gmf/evaluation/report.hpp"
#include "gmf/experiments/report.hpp"
#include "gmf/geometry/fpfh.hpp"
#include "gmf/io/atomic_file.hpp"
#include "gmf/io/image.hpp"
#include "gmf/io/point_cloud_io.hpp"
#include "gmf/io/rgbd.hpp"
#include "gmf/models/gmf/image_preprocessing.hpp"
#include "gmf/pipeline/evaluate_dataset.hpp"
#include "gmf/pipeline/keypoint_cache.hpp"
#include "gmf/training/gmf_timing.hpp"
#include "gmf/training/run_log.hpp"
#include "gmf/training/trainer.hpp"
#include "learned_methods.hpp"
#include "shipped_models.hpp"

namespace gmf::app {

namespace {

namespace fs = std::filesystem;

struct ExperimentArgs {
    std::string name, data, models, out, split = "test", benchmark = "all";
    std::vector<std::string> backbones = {"pointdsc", "pointcn", "3dregnet", "dgr"};
    std::string study_backbone = "pointdsc";  // losses, ablation
    std::size_t max_pairs = 0;
    // Every row's putative correspondences sampled to this many (RegisterOptions), e.g. to a
    // density-dependent model's training density (DGR); 0 = all.
    std::size_t max_correspondences = 0;
    int ransac_iterations = 50000;
    int threads = 0;  // 0 = all cores
    bool quiet = false;
    // Texture-missing mode: pairs without images are scored too, with views rendered from their
    // clouds (pipeline::EvaluateOptions::render_missing_views).
    std::string texture_missing = "skip";  // skip | render
    // Missing models: trained when `train` is set, with this budget (sized for 2 CPU cores).
    bool train = false;
    std::string train_data;  // a `gmf synth` root (train + val splits); default --data
    int train_epochs = 4;
    std::size_t train_steps = 25, train_batch = 4, train_correspondences = 500;
    int64_t train_layers = 0, train_channels = 0;  // 0: the backbone's defaults (12, 128)
    int64_t dgr_channels = 32;  // DGR's ResUNet width: 32 keeps it trainable on a CPU
    double train_min_inlier_ratio = 0.0;  // TrainOptions::min_inlier_ratio (the curriculum)
    double train_lr = 0.0;                // 0: the backbone's default (TrainOptions::for_model)
    // The image encoder of the variants that have one (TrainOptions::image_encoder_weights).
    std::string train_image_encoder;
    bool train_freeze_image_encoder = false;
    std::uint64_t seed = 0;
    // 3dregnet's solver at test (LearnedFlags::regnet_solver) and, with --train, in validation.
    std::string regnet_solver = "regression";
    // timing
    std::vector<int64_t> timing_sizes = {1000, 5000};
    int timing_repetitions = 5;
    // One FPFH computation per fragment for every row of the experiment.
    std::shared_ptr<pipeline::KeypointCache> keypoints = std::make_shared<pipeline::KeypointCache>();
};

// A model an experiment needs: where to find it, or how to train it.
struct ModelVariant {
    std::string name;                  // file stem in --models, e.g. "pointdsc+gmf-no-lcpe"
    std::vector<std::string> aliases;  // other stems that are the same model (e.g. "pointdsc")
    std::string backbone;
    // Applied on TrainOptions::for_model(backbone) when it has to be trained.
    std::function<void(training::TrainOptions&)> configure;
};

// One benchmark of the data to run on.
struct ExperimentSet {
    fs::path root;
    std::string benchmark;
    // The dataset's descriptor and RANSAC settings (RegisterOptions::for_dataset), with the FPFH
    // a prepared cache was made with (prepared.json), so the rows match as `gmf prepare` did.
    pipeline::RegisterOptions registration;
};

// --data: a prepared cache (prepared.json), a `gmf synth` root (its --split) or a layout root.
std::vector<ExperimentSet> experiment_sets(const ExperimentArgs& a) {
    std::vector<ExperimentSet> sets;
    const fs::path data = a.data;
    if (fs::exists(data / "prepared.json")) {
        const data::PreparedManifest m = data::read_prepared_manifest(data);
        for (const data::PreparedSet& s : m.sets) {
            // A synth cache holds train/val/test: only the requested split is scored.
            if ((s.label == "train" || s.label == "val" || s.label == "test") && s.label != a.split)
                continue;
            ExperimentSet set{s.root, s.benchmark,
                              pipeline::RegisterOptions::for_dataset(
                                  evaluation::dataset_for_benchmark(s.benchmark))};
            if (m.fpfh) set.registration.fpfh = *m.fpfh;
            sets.push_back(set);
        }
    } else {
        const fs::path root = data::resolve_split(data, a.split);
        const auto benches = a.benchmark == "all" ? data::FragmentDataset::benchmarks(root)
                                                  : std::vector<std::string>{a.benchmark};
        for (const auto& b : benches) {
            sets.push_back(
                {root, b, pipeline::RegisterOptions::for_dataset(evaluation::dataset_for_benchmark(b))});
        }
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

evaluation::Protocol experiment_protocol(const std::string& benchmark) {
    return evaluation::Protocol::for_dataset(evaluation::dataset_for_benchmark(benchmark));
}

// DIR/<name>.pt or DIR/<name>/best.pt; empty when neither exists.
fs::path experiment_model(const fs::path& dir, const std::string& name) {
    if (dir.empty()) return {};
    if (fs::exists(dir / (name + ".pt"))) return dir / (name + ".pt");
    if (fs::exists(dir / name / "best.pt")) return dir / name / "best.pt";
    return {};
}

// A model that is a run folder's best.pt whose run stopped early is used, with a line saying so.
fs::path experiment_checked(const fs::path& model) {
    if (model.filename() == "best.pt") {
        const auto [done, asked] = training::read_run_progress(model.parent_path());
        if (done >= 0 && done < asked) {
            std::fprintf(stderr,
                         "gmf experiment: %s: its run stopped after epoch %d of %d; give --train "
                         "(with the run's --train-* budget) to finish it\n",
                         model.string().c_str(), done, asked);
        }
    }
    return model;
}

// --models, or the shipped models when it is not given.
fs::path experiment_models_dir(const ExperimentArgs& a) {
    return a.models.empty() ? shipped_models_dir() : fs::path(a.models);
}

// The variant's weights: from --models (its name, then its aliases), from an earlier --train of
// this OUT, or trained now with --train; empty when none and --train is off.
fs::path experiment_resolve(const ExperimentArgs& a, const ModelVariant& v) {
    const fs::path dir = experiment_models_dir(a);
    const fs::path run = fs::path(a.out) / "models" / v.name;
    // An interrupted --train leaves best.pt of its first epochs beside last.pt: with --train that
    // run is continued to --train-epochs rather than scored as if it had finished (a model of
    // that name elsewhere in --models still wins).
    const bool unfinished = a.train && fs::exists(run / "last.pt") &&
                            training::read_run_progress(run).epochs_done < a.train_epochs;
    const auto usable = [&](const fs::path& p) {
        return !p.empty() && !(unfinished && fs::weakly_canonical(p.parent_path()) ==
                                                 fs::weakly_canonical(run));
    };
    if (auto p = experiment_model(dir, v.name); usable(p)) return experiment_checked(p);
    for (const auto& alias : v.aliases) {
        if (auto p = experiment_model(dir, alias); usable(p)) return experiment_checked(p);
    }
    if (!unfinished && fs::exists(run / "best.pt")) return experiment_checked(run / "best.pt");
    if (!a.train) return {};
    training::TrainOptions o = training::TrainOptions::for_model(v.backbone);
    o.dataset = a.train_data.empty() ? a.data : a.train_data;
    o.out = run;
    o.cache_dir = fs::path(a.out) / "models" / "cache";
    o.epochs = a.train_epochs;
    o.steps_per_epoch = a.train_steps;
    o.batch_size = a.train_batch;
    o.num_correspondences = a.train_correspondences;
    o.val_correspondences = a.train_correspondences;
    o.seed = a.seed;
    o.threads = a.threads;
    o.progress = !a.quiet;
    if (a.train_layers > 0) o.num_layers = a.train_layers;
    if (a.train_channels > 0) o.num_channels = a.train_channels;
    if (v.backbone == "dgr" && a.train_channels <= 0) o.num_channels = a.dgr_channels;
    o.min_inlier_ratio = a.train_min_inlier_ratio;
    if (a.train_lr > 0) o.learning_rate = a.train_lr;
    if (v.backbone == "3dregnet") o.regnet3d_solver = a.regnet_solver;
    if (v.configure) v.configure(o);
    if (o.has_image_encoder()) {
        o.image_encoder_weights = a.train_image_encoder;
        o.freeze_image_encoder = a.train_freeze_image_encoder;
    }
    // An interrupted earlier --train continues where it stopped.
    o.resume = fs::exists(run / "last.pt");
    std::fprintf(stderr, "gmf experiment: training %s (%d epochs x %zu steps of %zu x %zu) into %s\n",
                 v.name.c_str(), o.epochs, o.steps_per_epoch, o.batch_size,
                 o.num_correspondences, run.string().c_str());
    const training::TrainResult r = training::train(o);
    return fs::exists(r.best) ? r.best : r.last;
}

// Resolves every variant or fails with the list of what is missing and how to get it.
std::vector<fs::path> experiment_require(const ExperimentArgs& a,
                                         const std::vector<ModelVariant>& variants) {
    std::vector<fs::path> paths;
    std::string missing;
    for (const auto& v : variants) {
        paths.push_back(experiment_resolve(a, v));
        if (paths.back().empty()) missing += (missing.empty() ? "" : ", ") + v.name;
    }
    if (!missing.empty()) {
        const fs::path dir = experiment_models_dir(a);
        throw IoError((dir.empty() ? std::string("no --models folder") : dir.string()) +
                      ": no model " + missing + " (<name>.pt or <name>/best.pt); give --train to "
                      "train the missing ones within the --train-* budget");
    }
    return paths;
}

// The plain backbone and its GMF form, as `generalization` and the robustness studies use them.
ModelVariant experiment_plain(const std::string& m) { return {m, {}, m, {}}; }
ModelVariant experiment_gmf(const std::string& m) {
    return {m + "+gmf", {}, m, [](training::TrainOptions& o) { o.gmf = true; }};
}

using experiments::ExperimentRow;

pipeline::EvaluateResult experiment_evaluate(const ExperimentArgs& a, const ExperimentSet& set,
                                             const std::string& method, const fs::path& weights,
                                             const data::ImagePerturbation& perturbation = {},
                                             bool dgr_safeguard = true) {
    pipeline::EvaluateOptions eo;
    eo.registration = set.registration;
    eo.registration.method = method;
    eo.registration.ransac.max_iterations = a.ransac_iterations;
    eo.registration.max_correspondences = a.max_correspondences;
    eo.keypoints = a.keypoints;
    eo.detailed_pairs = 1;  // the report draws each row's first pair
    if (!weights.empty()) {
        LearnedFlags lf;
        lf.weights = weights.string();
        lf.threads = a.threads;
        lf.no_safeguard = method == "dgr" && !dgr_safeguard;
        if (method == "3dregnet") lf.regnet_solver = a.regnet_solver;
        bind_learned_method(eo.registration, lf);
    }
    eo.protocol = experiment_protocol(set.benchmark);
    eo.progress = !a.quiet;
    eo.view_perturbation = perturbation;
    eo.render_missing_views = a.texture_missing == "render";
    data::FragmentDatasetOptions fo;
    fo.benchmark = set.benchmark;
    fo.max_pairs = a.max_pairs;
    fo.with_images_only = a.texture_missing != "render";
    const data::FragmentDataset ds(set.root, fo);
    return pipeline::evaluate_dataset(ds, eo);
}

// The first pair of `set` whose two fragments have images, with its FPFH correspondences (from
// the experiment's keypoint cache); nullopt when there is none. The timing study times GMF on it.
struct ExperimentPair {
    data::FragmentPair pair;
    Correspondences correspondences;
};
std::optional<ExperimentPair> experiment_first_pair(const ExperimentArgs& a,
                                                    const ExperimentSet& set) {
    data::FragmentDatasetOptions fo;
    fo.benchmark = set.benchmark;
    fo.max_pairs = 1;
    fo.with_images_only = true;
    const data::FragmentDataset ds(set.root, fo);
    if (ds.pairs().empty()) return std::nullopt;
    const data::FragmentPair& p = ds.pairs().front();
    const pipeline::RegisterOptions& ro = set.registration;
    return ExperimentPair{p, pipeline::match_keypoints(*a.keypoints->get(p.src_cloud, ro.fpfh),
                                                       *a.keypoints->get(p.tgt_cloud, ro.fpfh), ro)};
}

void experiment_write(const ExperimentArgs& a, const std::vector<ExperimentRow>& rows,
                      const std::vector<evaluation::MethodComparison>& comparisons,
                      const std::string& intro) {
    experiments::ExperimentReport report;
    report.name = a.name;
    report.data = a.data;
    report.intro = intro;
    // What changes every row's numbers and is not the default is said above the table.
    if (a.max_correspondences > 0) {
        report.settings += " Every pair's putative correspondences are sampled to " +
                           std::to_string(a.max_correspondences) + ".";
    }
    if (a.regnet_solver != "regression") {
        report.settings += " 3dregnet uses its " + a.regnet_solver + " solver.";
    }
    report.settings_json = {{"ransac_iterations", a.ransac_iterations},
                            {"max_correspondences", a.max_correspondences},
                            {"regnet_solver", a.regnet_solver}};
    report.rows = rows;
    report.comparisons = comparisons;
    std::printf("%s", experiments::report_markdown(report).c_str());
    experiments::write_report(report, a.out);
    std::fprintf(stderr, "gmf experiment: wrote %s.{md,json,html} in %s\n", a.name.c_str(),
                 a.out.c_str());
}

// W and Wo of one backbone on every set; DGR twice, as the paper reports it: "DGR" (the network's
// weighted Procrustes alone) and "DGR (s.g)" (with its RANSAC safeguard).
void experiment_w_wo(const ExperimentArgs& a, const std::vector<ExperimentSet>& sets,
                     const std::string& m, const fs::path& wo, const fs::path& w,
                     std::vector<ExperimentRow>* rows,
                     std::vector<evaluation::MethodComparison>* comparisons) {
    std::vector<std::pair<std::string, bool>> forms = {{m, true}};
    if (m == "dgr") forms = {{"dgr", false}, {"dgr (s.g)", true}};
    for (const auto& set : sets) {
        for (const auto& [label, safeguard] : forms) {
            ExperimentRow r_wo{label + " / " + set.benchmark, m, "Wo", set.benchmark,
                               experiment_evaluate(a, set, m, wo, {}, safeguard)};
            ExperimentRow r_w{label + "+gmf / " + set.benchmark, m, "W", set.benchmark,
                              experiment_evaluate(a, set, m, w, {}, safeguard)};
            comparisons->push_back({label + " / " + set.benchmark, r_w.result.summary,
                                    r_wo.result.summary});
            rows->push_back(std::move(r_wo));
            rows->push_back(std::move(r_w));
        }
    }
}

std::vector<ExperimentRow> experiment_ransac_rows(const ExperimentArgs& a,
                                                  const std::vector<ExperimentSet>& sets) {
    std::vector<ExperimentRow> rows;
    for (const auto& set : sets) {
        rows.push_back({"ransac-" + std::to_string(a.ransac_iterations / 1000) + "k / " + set.benchmark,
                        "ransac", "", set.benchmark, experiment_evaluate(a, set, "ransac", {})});
    }
    return rows;
}

void run_generalization(const ExperimentArgs& a) {
    const auto sets = experiment_sets(a);
    std::vector<ExperimentRow> rows = experiment_ransac_rows(a, sets);
    std::vector<evaluation::MethodComparison> comparisons;
    std::size_t found = 0;
    for (const auto& m : a.backbones) {
        const fs::path wo = experiment_resolve(a, experiment_plain(m));
        const fs::path w = experiment_resolve(a, experiment_gmf(m));
        if (wo.empty() || w.empty()) {
            std::fprintf(stderr, "gmf experiment: %s: no %s in %s; skipped (--train trains it)\n",
                         m.c_str(), wo.empty() ? m.c_str() : (m + "+gmf").c_str(),
                         experiment_models_dir(a).string().c_str());
            continue;
        }
        ++found;
        experiment_w_wo(a, sets, m, wo, w, &rows, &comparisons);
    }
    if (found == 0) {
        throw IoError(experiment_models_dir(a).string() +
                      ": no backbone has both <model>.pt and <model>+gmf.pt (or run folders "
                      "<model>/best.pt, <model>+gmf/best.pt); give --train to train them");
    }
    experiment_write(a, rows, comparisons,
                     "W (with GMF) vs Wo (the plain backbone) on the pairs with two images, next to "
                     "RANSAC on the same correspondences (paper Table 2). DGR is the network's "
                     "weighted Procrustes alone, DGR (s.g) falls back to RANSAC when its weights "
                     "are too few.");
}

// The paper's loss study (Table 4): the study backbone trained with each set of losses, W and Wo.
void run_losses(const ExperimentArgs& a) {
    const auto sets = experiment_sets(a);
    const std::string& m = a.study_backbone;
    struct Loss {
        std::string name, label;
        double sm, t;
    };
    // PointDSC's own training is BCE + SM: those models are the plain <m> and <m>+gmf.
    const std::vector<Loss> losses = {{"bce", "BCE", 0, 0}, {"bce+sm", "BCE+SM", 1, 0},
                                      {"bce+t", "BCE+T", 0, 1}};
    std::vector<ExperimentRow> rows = experiment_ransac_rows(a, sets);
    std::vector<evaluation::MethodComparison> comparisons;
    for (const auto& l : losses) {
        const auto defaults = training::LossWeights::for_model(m);
        const bool is_default = defaults.spectral_matching == l.sm && defaults.transformation == l.t;
        const auto set_losses = [l](training::TrainOptions& o) {
            o.losses.spectral_matching = l.sm;
            o.losses.transformation = l.t;
        };
        ModelVariant wo{m + "-" + l.name, {}, m, set_losses};
        ModelVariant w{m + "+gmf-" + l.name, {}, m, [set_losses](training::TrainOptions& o) {
                           set_losses(o);
                           o.gmf = true;
                       }};
        if (is_default) {
            wo.aliases = {m};
            w.aliases = {m + "+gmf"};
        }
        const auto paths = experiment_require(a, {wo, w});
        for (const auto& set : sets) {
            ExperimentRow r_wo{m + " [" + l.label + "] / " + set.benchmark, m, "Wo " + l.label,
                               set.benchmark, experiment_evaluate(a, set, m, paths[0])};
            ExperimentRow r_w{m + "+gmf [" + l.label + "] / " + set.benchmark, m, "W " + l.label,
                              set.benchmark, experiment_evaluate(a, set, m, paths[1])};
            comparisons.push_back({m + " [" + l.label + "] / " + set.benchmark, r_w.result.summary,
                                   r_wo.result.summary});
            rows.push_back(std::move(r_wo));
            rows.push_back(std::move(r_w));
        }
    }
    experiment_write(a, rows, comparisons,
                     m + " trained with BCE, BCE + spectral matching (its default) and BCE + "
                     "transformation loss, each without (Wo) and with (W) GMF (paper Table 4).");
}

// The paper's ablation (Table 7): GMF with one component removed at a time, against the full GMF
// and the plain backbone (= without Fusion-2, where every image path ends).
void run_ablation(const ExperimentArgs& a) {
    const auto sets = experiment_sets(a);
    const std::string& m = a.study_backbone;
    const std::vector<std::pair<std::string, ModelVariant>> variants = {
        {"none (plain " + m + ")", experiment_plain(m)},
        {"w/o Fusion-1", {m + "+gmf-no-fusion1", {}, m, [](training::TrainOptions& o) {
                              o.gmf = true;
                              o.gmf_fusion1 = false;
                          }}},
        {"w/o LCPE", {m + "+gmf-no-lcpe", {}, m, [](training::TrainOptions& o) {
                          o.gmf = true;
                          o.gmf_lcpe = false;
                      }}},
        {"full GMF", experiment_gmf(m)},
        // The paper's two baselines: colours sampled through each camera as 6 more inputs, and
        // ResNet features at the end points' pixels concatenated to F_p (no fusion layers).
        {"[xyz rgb] concatenation", {m + "-concat-rgb", {}, m, [](training::TrainOptions& o) {
                                         o.texture_concat = "rgb";
                                     }}},
        {"texture-feature concatenation",
         {m + "-concat-features", {}, m, [](training::TrainOptions& o) {
              o.texture_concat = "features";
          }}},
        // Beyond the paper (issue 4 item 6), each against the same plain backbone.
        {"GMF, LCPE in Morton order", {m + "+gmf-morton", {}, m, [](training::TrainOptions& o) {
                                           o.gmf = true;
                                           o.gmf_lcpe_order = "morton";
                                       }}},
        {"GMF + pixel encoding", {m + "+gmf-pixel-pe", {}, m, [](training::TrainOptions& o) {
                                      o.gmf = true;
                                      o.gmf_pixel_pe = true;
                                  }}},
    };
    std::vector<ModelVariant> vs;
    for (const auto& v : variants) vs.push_back(v.second);
    const auto paths = experiment_require(a, vs);
    std::vector<ExperimentRow> rows;
    std::vector<evaluation::MethodComparison> comparisons;
    for (const auto& set : sets) {
        std::vector<ExperimentRow> set_rows;
        for (std::size_t k = 0; k < variants.size(); ++k) {
            set_rows.push_back({m + " " + variants[k].first + " / " + set.benchmark, m,
                                variants[k].first, set.benchmark,
                                experiment_evaluate(a, set, m, paths[k])});
        }
        // Each variant against the plain backbone: what the part that is left buys.
        for (std::size_t k = 1; k < set_rows.size(); ++k) {
            comparisons.push_back({m + " " + variants[k].first + " / " + set.benchmark,
                                   set_rows[k].result.summary, set_rows[0].result.summary});
        }
        for (auto& r : set_rows) rows.push_back(std::move(r));
    }
    experiment_write(a, rows, comparisons,
                     "GMF on " + m + " with one component removed, and the two concatenation "
                     "baselines (paper Table 7); the deltas are each variant minus the plain "
                     "backbone.");
}

// lighting / noise: every GMF model under each perturbation of one view (the target's).
void run_robustness(const ExperimentArgs& a, const std::vector<std::string>& specs,
                    const std::string& intro) {
    const auto sets = experiment_sets(a);
    std::vector<ExperimentRow> rows;
    std::size_t found = 0;
    for (const auto& m : a.backbones) {
        const fs::path w = experiment_resolve(a, experiment_gmf(m));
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
    if (found == 0) {
        throw IoError(experiment_models_dir(a).string() +
                      ": no <model>+gmf.pt (or <model>+gmf/best.pt) model; give --train to train one");
    }
    experiment_write(a, rows, {}, intro);
}

// The paper's Table 1 on this machine: a real pair of the data (its FPFH correspondences, drawn
// to each N with replacement when it has fewer, and its two views) through each GMF component.
void run_timing(const ExperimentArgs& a) {
    const auto sets = experiment_sets(a);
    const auto first = experiment_first_pair(a, sets.front());
    if (!first) {
        throw IoError(sets.front().root.string() + ": no pair with two images to time GMF on");
    }
    const data::FragmentPair& p = first->pair;
    const Correspondences& c = first->correspondences;
    models::ImagePreprocessing ip;  // the reference's 160×120
    const torch::Tensor src_image = models::image_tensor(io::read_color_image(p.src_image), ip).unsqueeze(0);
    const torch::Tensor tgt_image = models::image_tensor(io::read_color_image(p.tgt_image), ip).unsqueeze(0);
    training::GMFTimingOptions to;
    to.sizes = a.timing_sizes;
    to.repetitions = a.timing_repetitions;
    to.threads = a.threads;
    const auto timing = training::time_gmf_components(
        [&](int64_t n) {
            Rng rng(a.seed ^ static_cast<std::uint64_t>(n));
            Correspondences s;
            for (int64_t k = 0; k < n; ++k) {
                const std::size_t i = static_cast<std::size_t>(n) <= c.size()
                                          ? static_cast<std::size_t>(k) * c.size() / static_cast<std::size_t>(n)
                                          : static_cast<std::size_t>(rng.uniform() * static_cast<double>(c.size())) % c.size();
                s.src.push_back(c.src[i]);
                s.tgt.push_back(c.tgt[i]);
            }
            models::BackboneInput in = models::BackboneInput::from_correspondences(s);
            in.src_image = src_image;
            in.tgt_image = tgt_image;
            return in;
        },
        to);
    const fs::path out = a.out;
    fs::create_directories(out);
    const std::string what = p.scene + " (" + std::to_string(p.i) + ", " + std::to_string(p.j) +
                             "), " + std::to_string(c.size()) + " FPFH correspondences, views " +
                             std::to_string(ip.width) + "×" + std::to_string(ip.height) + ", " +
                             std::to_string(a.threads) + " threads, median of " +
                             std::to_string(a.timing_repetitions) + " runs";
    const std::string intro = "Wall time of each GMF component and of the whole PointDSC forward "
                              "with and without GMF (paper Table 1), on " + what + ".";
    const std::string table = training::gmf_timing_markdown(timing);
    const std::string md = "# timing\n\n" + intro + "\n\n" + table;
    std::printf("%s", md.c_str());
    io::write_file_atomic(out / "timing.md", md);
    nlohmann::json j = {{"experiment", "timing"}, {"data", a.data}, {"pair", what},
                        {"rows", nlohmann::json::array()}, {"overhead_percent", timing.overhead_percent}};
    for (const auto& r : timing.rows) {
        j["rows"].push_back({{"component", r.component}, {"n", r.n}, {"ms", r.ms}, {"share", r.share}});
    }
    io::write_file_atomic(out / "timing.json", j.dump(2) + "\n");
    evaluation::HtmlReport html("gmf experiment timing");
    html.section("Timing");
    html.paragraph(intro);
    html.table(evaluation::parse_markdown_table(table));
    evaluation::BarChart chart;
    for (int64_t n : a.timing_sizes) chart.series.push_back("N = " + std::to_string(n));
    for (const auto& r : timing.rows) {
        if (r.n == a.timing_sizes.front()) chart.groups.push_back(r.component);
    }
    chart.values.assign(chart.series.size(), std::vector<double>(chart.groups.size(), 0.0));
    for (const auto& r : timing.rows) {
        const auto s = std::find(a.timing_sizes.begin(), a.timing_sizes.end(), r.n) - a.timing_sizes.begin();
        const auto g = std::find(chart.groups.begin(), chart.groups.end(), r.component) - chart.groups.begin();
        if (static_cast<std::size_t>(g) < chart.groups.size()) chart.values[s][g] = r.ms;
    }
    evaluation::ChartOptions co;
    co.title = "wall ms per component";
    co.y_label = "ms";
    co.width = 900;
    html.svg(evaluation::bar_chart_svg(chart, co));
    html.write(out / "timing.html");
    std::fprintf(stderr, "gmf experiment: wrote timing.{md,json,html} in %s\n", out.string().c_str());
}

}  // namespace

void add_experiment(CLI::App& app) {
    auto a = std::make_shared<ExperimentArgs>();
    auto* cmd = app.add_subcommand(
        "experiment",
        "run one of the paper's studies on a dataset and write NAME.md, NAME.json and NAME.html "
        "(docs/experiments.md)");
    cmd->add_option("name", a->name, "generalization, losses, lighting, noise, ablation or timing")
        ->required()
        ->check(CLI::IsMember({"generalization", "losses", "lighting", "noise", "ablation", "timing"}));
    cmd->add_option("--data", a->data,
                    "a `gmf prepare` cache, a `gmf synth` root or a folder in the fragment layout")
        ->required();
    cmd->add_option("--models", a->models,
                    "folder of <name>.pt (or <name>/best.pt run folders): <model> (Wo), "
                    "<model>+gmf (W), the studies' variants (docs/experiments.md); default: the "
                    "models shipped with gmf");
    cmd->add_option("--out", a->out, "output folder (created)")->required();
    cmd->add_option("--split", a->split, "split of a `gmf synth` root or cache")->capture_default_str();
    cmd->add_option("--benchmark", a->benchmark, "3DMatch, 3DLoMatch, KITTI or all")
        ->capture_default_str();
    cmd->add_option("--backbones", a->backbones, "backbones of generalization, lighting, noise")
        ->capture_default_str();
    cmd->add_option("--study-backbone", a->study_backbone,
                    "the backbone of losses and ablation (the paper: pointdsc for losses, "
                    "3DRegNet for the ablation)")
        ->capture_default_str();
    cmd->add_option("--max-pairs", a->max_pairs, "at most this many pairs per benchmark (0 = all)")
        ->capture_default_str();
    cmd->add_option("--max-correspondences", a->max_correspondences,
                    "sample every pair's putative correspondences to this many, in every row "
                    "(seeded; 0 = all)")
        ->capture_default_str();
    cmd->add_option("--iterations,--ransac-iterations", a->ransac_iterations, "the RANSAC baseline's iterations")
        ->capture_default_str();
    cmd->add_option("--threads", a->threads, "LibTorch threads (0 = all cores)")
        ->capture_default_str();
    cmd->add_flag("--train", a->train,
                  "train the models the study needs and --models lacks, into OUT/models/<name>/");
    cmd->add_option("--train-data", a->train_data,
                    "a `gmf synth` root whose train/val splits --train uses (default: --data)");
    cmd->add_option("--train-epochs", a->train_epochs, "--train: epochs")->capture_default_str();
    cmd->add_option("--train-steps", a->train_steps, "--train: steps per epoch")->capture_default_str();
    cmd->add_option("--train-batch", a->train_batch, "--train: pairs per step")->capture_default_str();
    cmd->add_option("--train-correspondences", a->train_correspondences,
                    "--train: correspondences per pair")
        ->capture_default_str();
    cmd->add_option("--train-layers", a->train_layers, "--train: network blocks (0 = the backbone's)")
        ->capture_default_str();
    cmd->add_option("--train-channels", a->train_channels, "--train: feature width (0 = the backbone's)")
        ->capture_default_str();
    cmd->add_option("--dgr-channels", a->dgr_channels, "--train: DGR's ResUNet width C")
        ->capture_default_str();
    cmd->add_option("--train-min-inlier-ratio", a->train_min_inlier_ratio,
                    "--train: at least this share of true inliers per training set (curriculum)")
        ->check(CLI::Range(0.0, 0.99))
        ->capture_default_str();
    cmd->add_option("--train-lr", a->train_lr,
                    "--train: learning rate (0 = the backbone's default: Adam 1e-4, DGR SGD 0.1)")
        ->check(CLI::NonNegativeNumber)
        ->capture_default_str();
    cmd->add_option("--train-image-encoder", a->train_image_encoder,
                    "--train: start the image encoder of the GMF / feature-concatenation variants "
                    "from this file (torchvision resnet34, or a gmf model with an encoder)")
        ->check(CLI::ExistingFile);
    cmd->add_flag("--train-freeze-image-encoder", a->train_freeze_image_encoder,
                  "--train: do not train those variants' image encoder");
    cmd->add_option("--seed", a->seed, "seed of --train and of timing's sampling")->capture_default_str();
    cmd->add_option("--regnet-solver", a->regnet_solver,
                    "3dregnet's solver: regression (its pose head) or svd (weighted Procrustes of "
                    "its weights); --train also validates with it")
        ->check(CLI::IsMember({"regression", "svd"}))
        ->capture_default_str();
    cmd->add_option("--timing-sizes", a->timing_sizes, "timing: correspondence counts N")
        ->capture_default_str();
    cmd->add_option("--timing-repetitions", a->timing_repetitions, "timing: runs per component (median)")
        ->capture_default_str();
    cmd->add_option("--texture-missing", a->texture_missing,
                    "skip the pairs without images, or render their views from the clouds "
                    "(texture-missing mode) and score them too")
        ->check(CLI::IsMember({"skip", "render"}))
        ->capture_default_str();
    cmd->add_flag("--quiet", a->quiet, "no progress output");
    cmd->callback([a] {
        if (a->threads == 0)
            a->threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
        if (a->name == "generalization") {
            run_generalization(*a);
        } else if (a->name == "losses") {
            run_losses(*a);
        } else if (a->name == "ablation") {
            run_ablation(*a);
        } else if (a->name == "timing") {
            run_timing(*a);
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
