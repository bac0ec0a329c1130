// SPDX-License-Identifier: MIT
#include "register_report.hpp"

#include <cstdio>
#include <filesystem>
#include <sstream>
#include <vector>

#include "gmf/evaluation/metrics.hpp"
#include "registration_flags.hpp"

namespace gmf::app {

namespace {

std::string report_fixed(double v, int digits) {
    std::ostringstream s;
    s.setf(std::ios::fixed);
    s.precision(digits);
    s << v;
    return s.str();
}

struct GroundTruthErrors {
    double re_deg = 0, te_m = 0;
    bool success = false;
};

GroundTruthErrors errors_against(const RegisterReport& report) {
    const auto& r = report.registration->result;
    GroundTruthErrors e;
    e.re_deg = evaluation::rotation_error_deg(r.T_tgt_src.topLeftCorner<3, 3>(),
                                              report.gt->topLeftCorner<3, 3>());
    e.te_m = evaluation::translation_error_m(r.T_tgt_src.topRightCorner<3, 1>(),
                                             report.gt->topRightCorner<3, 1>());
    e.success = r.valid && e.re_deg < report.protocol.max_rotation_deg &&
                e.te_m < report.protocol.max_translation_m;
    return e;
}

std::size_t inlier_count(const estimators::RegistrationResult& r) {
    std::size_t n = 0;
    for (const auto m : r.inlier_mask) n += m != 0;
    return n;
}

}  // namespace

nlohmann::json register_json(const RegisterReport& report) {
    const auto& o = *report.options;
    const auto& reg = *report.registration;
    const auto& r = reg.result;
    nlohmann::json j;
    j["method"] = o.method;
    if (!report.method_choice.empty()) j["method_choice"] = report.method_choice;
    if (o.estimator) {
        j["weights"] = report.weights_used;
        j["weights_file_sha256"] = report.weights_file_sha256;
        // Whether the final selection ran, and which hypothesis it kept.
        j["safeguard"] = report.safeguard;
        if (!r.selected.empty()) j["selected"] = r.selected;
    }
    j["gmf"] = report.fused;  // the images were fused into the decision
    j["images"] = report.images;
    j["preset"] = report.preset;
    j["options"] = registration_options_json(o);
    j["options"]["correspondences_file"] = report.correspondences_file;
    nlohmann::json T = nlohmann::json::array();
    for (int row = 0; row < 4; ++row) {
        T.push_back({r.T_tgt_src(row, 0), r.T_tgt_src(row, 1), r.T_tgt_src(row, 2),
                     r.T_tgt_src(row, 3)});
    }
    j["transform"] = T;
    j["valid"] = r.valid;
    if (!r.valid) j["reason"] = r.reason;
    std::vector<std::size_t> inliers;
    for (std::size_t i = 0; i < r.inlier_mask.size(); ++i) {
        if (r.inlier_mask[i]) inliers.push_back(i);
    }
    j["num_correspondences"] = reg.correspondences.size();
    j["num_inliers"] = inliers.size();
    j["inliers"] = inliers;
    if (report.gt) {
        const GroundTruthErrors e = errors_against(report);
        j["protocol"] = report.protocol.name;
        j["re_deg"] = e.re_deg;
        j["te_cm"] = e.te_m * 100.0;
        j["success"] = e.success;
    }
    if (o.free_space.enabled) {
        const pipeline::FreeSpaceVerification& v = reg.free_space;
        nlohmann::json f = {{"ran", v.ran}};
        if (v.ran) {
            f["changed"] = v.changed;
            f["candidates"] = v.candidates;
            f["violation"] = v.violation;
            f["estimate_violation"] = v.estimate_violation;
        } else {
            f["skipped"] = v.skipped;
        }
        j["free_space"] = f;
    }
    j["time_ms"] = report.time_ms;
    j["time_breakdown_ms"] = {{"descriptors", reg.descriptor_ms},
                              {"matching", reg.matching_ms},
                              {"estimation", reg.estimation_ms}};
    return j;
}

std::string register_summary_line(const RegisterReport& report) {
    const auto& o = *report.options;
    const auto& reg = *report.registration;
    const auto& r = reg.result;
    std::string what = o.method + (report.method_choice.empty() ? "" : " (auto)");
    if (o.estimator) {
        what += " [" + std::filesystem::path(report.weights_used).filename().string() +
                (report.fused ? ", images fused" : ", no images") +
                (r.selected.empty() ? "" : ", kept " + r.selected) + "]";
    }
    if (reg.free_space.changed) what += " (re-chosen by free space)";
    std::string errors;
    if (report.gt) {
        const GroundTruthErrors e = errors_against(report);
        errors = " | RE " + report_fixed(e.re_deg, 2) + "° TE " + report_fixed(e.te_m * 100.0, 1) +
                 " cm: " + (e.success ? "success" : "failure") + " (" + report.protocol.name + ")";
    }
    const bool mutual = report.correspondences_file.empty() && o.match.mutual;
    return what + " | " + std::to_string(reg.correspondences.size()) + " " +
           (mutual ? "mutual " : "") + "correspondences, " + std::to_string(inlier_count(r)) +
           " inliers" + errors + " | " + report_fixed(report.time_ms, 0) + " ms";
}

}  // namespace gmf::app
