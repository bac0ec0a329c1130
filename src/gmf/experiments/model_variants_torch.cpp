// SPDX-License-Identifier: MIT
#include <cstdio>

#include "gmf/core/error.hpp"
#include "gmf/experiments/model_variants.hpp"
#include "gmf/training/run_log.hpp"
#include "gmf/training/trainer.hpp"

namespace gmf::experiments {

namespace fs = std::filesystem;

namespace {

// DIR/<name>.pt or DIR/<name>/best.pt; empty when neither exists.
fs::path variant_file(const fs::path& dir, const std::string& name) {
    if (dir.empty()) return {};
    if (fs::exists(dir / (name + ".pt"))) return dir / (name + ".pt");
    if (fs::exists(dir / name / "best.pt")) return dir / name / "best.pt";
    return {};
}

// A run folder's best.pt whose run stopped early is used, with a line saying so.
fs::path variant_checked(const fs::path& model) {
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

fs::path train_variant(const ExperimentOptions& o, const ModelVariant& v, const fs::path& run) {
    const TrainBudget& b = o.train;
    training::TrainOptions t = training::TrainOptions::for_model(v.backbone);
    t.dataset = b.data.empty() ? o.data : b.data;
    t.out = run;
    t.cache_dir = o.out / "models" / "cache";
    t.epochs = b.epochs;
    t.steps_per_epoch = b.steps_per_epoch;
    t.batch_size = b.batch_size;
    t.num_correspondences = b.correspondences;
    t.val_correspondences = b.correspondences;
    t.seed = o.seed;
    t.threads = o.threads;
    t.progress = o.progress;
    if (b.layers > 0) t.backbone.num_layers = b.layers;
    if (b.channels > 0) t.backbone.num_channels = b.channels;
    if (v.backbone == "dgr" && b.channels <= 0) t.backbone.num_channels = b.dgr_channels;
    t.min_inlier_ratio = b.min_inlier_ratio;
    if (b.learning_rate > 0) t.learning_rate = b.learning_rate;
    if (v.backbone == "3dregnet") t.backbone.inference.regnet3d_solver = o.regnet_solver;
    if (v.configure) v.configure(t);
    if (t.backbone.has_image_encoder()) {
        t.image_encoder_weights = b.image_encoder;
        t.freeze_image_encoder = b.freeze_image_encoder;
    }
    // An interrupted earlier --train continues where it stopped.
    t.resume = fs::exists(run / "last.pt");
    std::fprintf(stderr, "gmf experiment: training %s (%d epochs x %zu steps of %zu x %zu) into %s\n",
                 v.name.c_str(), t.epochs, t.steps_per_epoch, t.batch_size, t.num_correspondences,
                 run.string().c_str());
    const training::TrainResult r = training::train(t);
    return fs::exists(r.best) ? r.best : r.last;
}

}  // namespace

ModelVariant plain_variant(const std::string& backbone) { return {backbone, {}, backbone, {}}; }

ModelVariant gmf_variant(const std::string& backbone) {
    return {backbone + "+gmf", {}, backbone, [](training::TrainOptions& o) { o.backbone.gmf = true; }};
}

fs::path resolve_variant(const ExperimentOptions& o, const ModelVariant& v) {
    const fs::path run = o.out / "models" / v.name;
    // An interrupted --train leaves best.pt of its first epochs beside last.pt: with --train that
    // run is continued to its epochs rather than scored as if it had finished (a model of that
    // name elsewhere in `models` still wins).
    const bool unfinished = o.train.enabled && fs::exists(run / "last.pt") &&
                            training::read_run_progress(run).epochs_done < o.train.epochs;
    const auto usable = [&](const fs::path& p) {
        return !p.empty() && !(unfinished && fs::weakly_canonical(p.parent_path()) ==
                                                 fs::weakly_canonical(run));
    };
    if (auto p = variant_file(o.models, v.name); usable(p)) return variant_checked(p);
    for (const auto& alias : v.aliases) {
        if (auto p = variant_file(o.models, alias); usable(p)) return variant_checked(p);
    }
    if (!unfinished && fs::exists(run / "best.pt")) return variant_checked(run / "best.pt");
    if (!o.train.enabled) return {};
    return train_variant(o, v, run);
}

std::vector<fs::path> require_variants(const ExperimentOptions& o,
                                       const std::vector<ModelVariant>& variants) {
    std::vector<fs::path> paths;
    std::string missing;
    for (const auto& v : variants) {
        paths.push_back(resolve_variant(o, v));
        if (paths.back().empty()) missing += (missing.empty() ? "" : ", ") + v.name;
    }
    if (!missing.empty()) {
        throw IoError((o.models.empty() ? std::string("no --models folder") : o.models.string()) +
                      ": no model " + missing + " (<name>.pt or <name>/best.pt); give --train to "
                      "train the missing ones within the --train-* budget");
    }
    return paths;
}

}  // namespace gmf::experiments
