// SPDX-License-Identifier: MIT
#include "gmf/training/run_log.hpp"

#include <cmath>
#include <cstdio>

#include "gmf/core/error.hpp"
#include "gmf/io/atomic_file.hpp"

namespace gmf::training {

namespace {

nlohmann::json run_log_number(double v) {
    return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
}

double run_log_read_number(const nlohmann::json& j, const char* key) {
    const auto& v = j.at(key);
    return v.is_null() ? std::numeric_limits<double>::quiet_NaN() : v.get<double>();
}

std::string run_log_cell(double v) {
    if (!std::isfinite(v)) return "";
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.9g", v);
    return buf;
}

}  // namespace

nlohmann::json epoch_json(const EpochRecord& r) {
    nlohmann::json steps = nlohmann::json::array();
    for (double v : r.step_losses) steps.push_back(run_log_number(v));
    return {{"epoch", r.epoch},
            {"learning_rate", r.learning_rate},
            {"loss", run_log_number(r.loss)},
            {"classification", run_log_number(r.classification)},
            {"spectral_matching", run_log_number(r.spectral_matching)},
            {"transformation", run_log_number(r.transformation)},
            {"regression", run_log_number(r.regression)},
            {"steps", r.steps},
            {"skipped_steps", r.skipped_steps},
            {"hard_negative_sets", r.hard_negative_sets},
            {"step_losses", steps},
            {"validated", r.validated},
            {"val_pairs", r.val_pairs},
            {"val_invalid", r.val_invalid},
            {"val_RR", r.val_rr},
            {"val_scene_RR", r.val_scene_rr},
            {"val_RE_deg", r.val_re_deg},
            {"val_TE_m", r.val_te_m},
            {"val_IP", r.val_ip},
            {"val_IR", r.val_ir},
            {"val_F1", r.val_f1},
            {"val_weight_AUC", run_log_number(r.val_weight_auc)},
            {"val_hard_AUC", run_log_number(r.val_hard_auc)},
            {"val_hard_AUC_outvoted", run_log_number(r.val_hard_auc_outvoted)},
            {"val_outvoted", r.val_outvoted},
            {"best", r.best},
            {"train_seconds", r.train_seconds},
            {"val_seconds", r.val_seconds}};
}

EpochRecord epoch_from_json(const nlohmann::json& j, const std::string& source) {
    EpochRecord r;
    try {
        r.epoch = j.at("epoch").get<int>();
        r.learning_rate = j.at("learning_rate").get<double>();
        r.loss = run_log_read_number(j, "loss");
        r.classification = run_log_read_number(j, "classification");
        r.spectral_matching = run_log_read_number(j, "spectral_matching");
        r.transformation = run_log_read_number(j, "transformation");
        r.regression = run_log_read_number(j, "regression");
        r.steps = j.at("steps").get<std::size_t>();
        r.skipped_steps = j.at("skipped_steps").get<std::size_t>();
        if (j.contains("hard_negative_sets")) {
            r.hard_negative_sets = j.at("hard_negative_sets").get<std::size_t>();
        }
        for (const auto& v : j.at("step_losses")) {
            r.step_losses.push_back(v.is_null() ? std::numeric_limits<double>::quiet_NaN()
                                                : v.get<double>());
        }
        r.validated = j.at("validated").get<bool>();
        r.val_pairs = j.at("val_pairs").get<std::size_t>();
        r.val_invalid = j.at("val_invalid").get<std::size_t>();
        r.val_rr = j.at("val_RR").get<double>();
        r.val_scene_rr = j.at("val_scene_RR").get<double>();
        r.val_re_deg = j.at("val_RE_deg").get<double>();
        r.val_te_m = j.at("val_TE_m").get<double>();
        r.val_ip = j.at("val_IP").get<double>();
        r.val_ir = j.at("val_IR").get<double>();
        r.val_f1 = j.at("val_F1").get<double>();
        if (j.contains("val_weight_AUC")) r.val_weight_auc = run_log_read_number(j, "val_weight_AUC");
        if (j.contains("val_hard_AUC")) {
            r.val_hard_auc = run_log_read_number(j, "val_hard_AUC");
            r.val_hard_auc_outvoted = run_log_read_number(j, "val_hard_AUC_outvoted");
            r.val_outvoted = j.at("val_outvoted").get<std::size_t>();
        }
        r.best = j.at("best").get<bool>();
        r.train_seconds = j.at("train_seconds").get<double>();
        r.val_seconds = j.at("val_seconds").get<double>();
    } catch (const nlohmann::json::exception& e) {
        throw FormatError(source + ": epoch record: " + e.what());
    }
    return r;
}

std::string epochs_csv(const std::vector<EpochRecord>& epochs) {
    std::string s =
        "epoch,learning_rate,loss,classification,spectral_matching,transformation,regression,"
        "steps,skipped_steps,val_pairs,val_invalid,val_RR,val_scene_RR,val_RE_deg,val_TE_cm,"
        "val_IP,val_IR,val_F1,best,train_seconds,val_seconds,val_weight_AUC,hard_negative_sets,"
        "val_hard_AUC,val_hard_AUC_outvoted,val_outvoted\n";
    for (const EpochRecord& r : epochs) {
        const auto v = [&r](double x) { return r.validated ? run_log_cell(x) : std::string(); };
        s += std::to_string(r.epoch) + "," + run_log_cell(r.learning_rate) + "," +
             run_log_cell(r.loss) + "," + run_log_cell(r.classification) + "," +
             run_log_cell(r.spectral_matching) + "," + run_log_cell(r.transformation) + "," +
             run_log_cell(r.regression) + "," + std::to_string(r.steps) + "," +
             std::to_string(r.skipped_steps) + "," +
             (r.validated ? std::to_string(r.val_pairs) : "") + "," +
             (r.validated ? std::to_string(r.val_invalid) : "") + "," + v(r.val_rr) + "," +
             v(r.val_scene_rr) + "," + v(r.val_re_deg) + "," + v(r.val_te_m * 100) + "," +
             v(r.val_ip) + "," + v(r.val_ir) + "," + v(r.val_f1) + "," + (r.best ? "1" : "0") +
             "," + run_log_cell(r.train_seconds) + "," + run_log_cell(r.val_seconds) + "," +
             v(r.val_weight_auc) + "," + std::to_string(r.hard_negative_sets) + "," +
             v(r.val_hard_auc) + "," + v(r.val_hard_auc_outvoted) + "," +
             (r.validated ? std::to_string(r.val_outvoted) : "") + "\n";
    }
    return s;
}

void write_run_logs(const std::filesystem::path& dir, const nlohmann::json& options,
                    const std::vector<EpochRecord>& epochs) {
    nlohmann::json list = nlohmann::json::array();
    for (const auto& r : epochs) list.push_back(epoch_json(r));
    io::write_file_atomic(dir / "log.csv", epochs_csv(epochs));
    io::write_file_atomic(dir / "log.json",
                          nlohmann::json{{"options", options}, {"epochs", list}}.dump(2) + "\n");
}

RunProgress read_run_progress(const std::filesystem::path& dir) {
    try {
        const auto j = nlohmann::json::parse(io::read_file(dir / "log.json"));
        return {static_cast<int>(j.at("epochs").size()), j.at("options").at("epochs").get<int>()};
    } catch (const std::exception&) {
        return {};
    }
}

}  // namespace gmf::training
