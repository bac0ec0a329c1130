// SPDX-License-Identifier: MIT
// TrainOptions (trainer.hpp): per-model defaults, validation, and the options' JSON form that
// run logs and checkpoints store and a resumed run is checked against.
#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "gmf/core/error.hpp"
#include "gmf/geometry/fpfh_json.hpp"
#include "gmf/models/backbone.hpp"
#include "gmf/training/trainer.hpp"

namespace gmf::training {

namespace fs = std::filesystem;

namespace {

// The variants' options and their defaults: absent from the JSON of a run that used the default.
const std::vector<std::pair<std::string, nlohmann::json>>& train_option_variant_defaults() {
    static const std::vector<std::pair<std::string, nlohmann::json>> d = {
        {"texture_concat", "none"},
        {"gmf_lcpe_order", "index"},
        {"gmf_pixel_pe", false},
        {"graph_features", false},
        {"min_inlier_ratio", 0.0},
        {"hard_negative_weight", 0.0},
        {"image_encoder_weights", ""},
        {"freeze_image_encoder", false},
        {"regnet3d_solver", "regression"}};
    return d;
}

}  // namespace

TrainOptions TrainOptions::for_model(const std::string& model) {
    TrainOptions o;
    o.model = model;
    o.losses = LossWeights::for_model(model);
    if (model == "dgr") {
        o.set_optimizer("sgd");
        // DGR's sparse convolutions sum over the occupied 6-d neighbours, so its features depend
        // on how many correspondences a pair has: the reference trains and tests it on all of
        // them, and a model trained on 1000 per pair calls most of a full FPFH set (~9400)
        // inliers (docs/training.md, "DGR is density dependent"). 10000 covers a whole 3DMatch
        // FPFH set; validation runs on every correspondence.
        o.num_correspondences = 10000;
        o.val_correspondences = 0;
    }
    return o;
}

void TrainOptions::set_optimizer(const std::string& name) {
    optimizer = name;
    if (name == "sgd") {
        learning_rate = 0.1;
        weight_decay = 1e-4;
        momentum = 0.8;
    } else {
        learning_rate = 1e-4;
        weight_decay = 1e-6;
    }
}

void TrainOptions::validate() const {
    const auto fail = [](const std::string& field, const std::string& value,
                         const std::string& why) {
        throw InvalidArgument("TrainOptions." + field + " = " + value + ": " + why);
    };
    const auto names = models::backbone_names();
    if (std::find(names.begin(), names.end(), model) == names.end()) {
        std::string list;
        for (const auto& n : names) list += (list.empty() ? "" : ", ") + n;
        fail("model", "'" + model + "'", "unknown backbone (known: " + list + ")");
    }
    if (out.empty()) fail("out", "''", "a run folder is required");
    if (epochs < 1) fail("epochs", std::to_string(epochs), "must be >= 1");
    if (batch_size < 1) fail("batch_size", std::to_string(batch_size), "must be >= 1");
    if (num_correspondences < 8) {
        fail("num_correspondences", std::to_string(num_correspondences), "must be >= 8");
    }
    // Checked here, before the pairs are prepared (minutes), not when the model is built.
    if ((freeze_image_encoder || !image_encoder_weights.empty()) && !backbone.has_image_encoder()) {
        fail(freeze_image_encoder ? "freeze_image_encoder" : "image_encoder_weights",
             freeze_image_encoder ? "true" : "'" + image_encoder_weights.string() + "'",
             "the model has no image encoder (it needs gmf on or texture_concat features)");
    }
    // A resumed run has the encoder in last.pt and does not read the file again.
    if (!image_encoder_weights.empty() && !resume && !fs::exists(image_encoder_weights)) {
        throw IoError(image_encoder_weights.string() + ": no such file (image encoder weights)");
    }
    if (backbone.inference.regnet3d_solver != models::RegNet3DSolver::kRegression &&
        model != "3dregnet") {
        fail("backbone.inference.regnet3d_solver",
             "'" + models::name_of(backbone.inference.regnet3d_solver) + "'",
             "only 3dregnet has a choice of solver");
    }
    if (!(min_inlier_ratio >= 0 && min_inlier_ratio < 1)) {
        fail("min_inlier_ratio", std::to_string(min_inlier_ratio), "must be in [0, 1)");
    }
    if (optimizer != "adam" && optimizer != "sgd") {
        fail("optimizer", "'" + optimizer + "'", "must be adam or sgd");
    }
    if (!std::isfinite(learning_rate) || !(learning_rate > 0)) {
        fail("learning_rate", std::to_string(learning_rate), "must be finite and > 0");
    }
    if (!std::isfinite(weight_decay) || weight_decay < 0) {
        fail("weight_decay", std::to_string(weight_decay), "must be finite and >= 0");
    }
    if (!(momentum >= 0 && momentum < 1)) {
        fail("momentum", std::to_string(momentum), "must be in [0, 1)");
    }
    if (!(lr_decay > 0 && lr_decay <= 1)) {
        fail("lr_decay", std::to_string(lr_decay), "must be in (0, 1]");
    }
    if (threads < 0) fail("threads", std::to_string(threads), "must be >= 0");
    backbone.validate();
    image_augment.validate();
    if (image_augment.kind != data::PerturbationKind::none &&
        !backbone.needs_images()) {
        fail("image_augment", "'" + image_augment.to_string() + "'",
             "an image augmentation needs gmf on or a texture baseline (the plain backbones see "
             "no image)");
    }
    losses.validate();
    augment.validate();
    fpfh.validate();
    if (stream) {
        if (steps_per_epoch == 0) {
            fail("steps_per_epoch", "0", "a stream has no epoch length of its own; give one");
        }
        if (backbone.needs_pixels()) {
            fail("stream", "true", "the pixel-reading variants (texture baselines, "
                                   "gmf_pixel_pe) do not train from a stream");
        }
        stream_options.validate();
    }
}

nlohmann::json TrainOptions::to_json() const {
    nlohmann::json j = {
        {"model", model},
        {"dataset", dataset.string()},
        {"out", out.string()},
        {"train_split", train_split},
        {"val_split", val_split},
        {"benchmark", benchmark},
        {"max_train_pairs", max_train_pairs},
        {"max_val_pairs", max_val_pairs},
        {"cache_dir", cache_dir.string()},
        {"fpfh", geometry::fpfh_options_json(fpfh)},
        {"mutual", match.mutual},
        {"num_layers", backbone.num_layers},
        {"num_channels", backbone.num_channels},
        {"sigma_d", backbone.sigma_d},
        {"inlier_threshold", backbone.inlier_threshold},
        {"gmf", backbone.gmf},
        {"gmf_fusion1", backbone.gmf_fusion1},
        {"gmf_lcpe", backbone.gmf_lcpe},
        {"image_augment", image_augment.to_string()},
        {"epochs", epochs},
        {"batch_size", batch_size},
        {"num_correspondences", num_correspondences},
        {"steps_per_epoch", steps_per_epoch},
        {"optimizer", optimizer},
        {"learning_rate", learning_rate},
        {"weight_decay", weight_decay},
        {"momentum", momentum},
        {"lr_decay", lr_decay},
        {"losses",
         {{"classification", losses.classification},
          {"spectral_matching", losses.spectral_matching},
          {"transformation", losses.transformation},
          {"regression", losses.regression},
          {"balanced_classification", losses.balanced_classification}}},
        {"augment",
         {{"enabled", augment.enabled},
          {"max_rotation", augment.max_rotation},
          {"max_translation", augment.max_translation},
          {"max_noise", augment.max_noise},
          {"swap", augment.swap}}},
        {"val_correspondences", val_correspondences},
        {"seed", seed},
        {"threads", threads},
        {"resume", resume},
        {"init_weights", init_weights.string()},
        {"progress", progress},
    };
    const nlohmann::json variants = {
        {"texture_concat", models::name_of(backbone.texture_concat)},
        {"gmf_lcpe_order", models::name_of(backbone.gmf_lcpe_order)},
        {"gmf_pixel_pe", backbone.gmf_pixel_pe},
        {"graph_features", backbone.graph_features},
        {"min_inlier_ratio", min_inlier_ratio},
        {"hard_negative_weight", losses.hard_negative},
        {"image_encoder_weights", image_encoder_weights.string()},
        {"freeze_image_encoder", freeze_image_encoder},
        {"regnet3d_solver", models::name_of(backbone.inference.regnet3d_solver)}};
    for (const auto& [key, def] : train_option_variant_defaults()) {
        if (variants[key] != def) j[key] = variants[key];
    }
    if (stream) j["stream"] = stream_options.to_json();
    return j;
}

void TrainOptions::check_resumes(const nlohmann::json& stored, const fs::path& last) const {
    const nlohmann::json given = to_json();
    const auto is_free = [](const std::string& k) {
        return k == "out" || k == "cache_dir" || k == "epochs" || k == "resume" ||
               k == "progress" || k == "threads";
    };
    const auto is_variant = [](const std::string& k) {
        for (const auto& item : train_option_variant_defaults()) {
            if (item.first == k) return true;
        }
        return false;
    };
    // The variants are written only when not the default: compare them with defaults filled in.
    for (const auto& [key, def] : train_option_variant_defaults()) {
        const nlohmann::json a = stored.contains(key) ? stored[key] : def;
        const nlohmann::json b = given.contains(key) ? given[key] : def;
        if (a != b) {
            throw InvalidArgument("--resume: option '" + key + "' is " + b.dump() +
                                  " here, but the run in " + last.string() + " used " + a.dump() +
                                  " (resume with the run's options)");
        }
    }
    for (const auto& [key, value] : given.items()) {
        if (is_free(key)) continue;
        if (is_variant(key)) continue;  // compared above, with their defaults filled in
        // Runs from before GMF existed have no "gmf" and were trained without it.
        if (key == "gmf" && !stored.contains(key) && value == false) continue;
        if (key == "image_augment" && !stored.contains(key) && value == "none") continue;
        if ((key == "gmf_fusion1" || key == "gmf_lcpe") && !stored.contains(key) && value == true) {
            continue;  // nor its ablations
        }
        if (!stored.contains(key) || stored[key] != value) {
            throw InvalidArgument("--resume: option '" + key + "' is " + value.dump() +
                                  " here, but the run in " + last.string() + " used " +
                                  (stored.contains(key) ? stored[key].dump() : "nothing") +
                                  " (resume with the run's options)");
        }
    }
}

}  // namespace gmf::training
