// SPDX-License-Identifier: MIT
// What `gmf register` writes about one registered pair: the --json document (units in its key
// names) and the one line for a person. Output only; cmd_register.cpp runs the registration.
#pragma once

#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "gmf/evaluation/protocol.hpp"
#include "gmf/pipeline/register_pair.hpp"

namespace gmf::app {

struct RegisterReport {
    const pipeline::RegisterOptions* options = nullptr;
    const pipeline::PairRegistration* registration = nullptr;
    std::string method_choice;        // auto_method's reason; empty when --method was given
    std::string weights_used;         // a learned method's weights file, else empty
    std::string weights_file_sha256;  // of that file
    bool safeguard = false;           // whether the final selection ran
    bool fused = false;               // the images went into the decision
    bool images = false;              // both images were given
    std::string preset;
    std::string correspondences_file;  // --corr, or empty
    std::optional<Eigen::Matrix4d> gt;  // --gt
    evaluation::Protocol protocol;      // the success thresholds for gt
    double time_ms = 0;
};

nlohmann::json register_json(const RegisterReport& report);
// "METHOD [WEIGHTS, images fused, kept X] | N mutual correspondences, K inliers | RE … | T ms".
std::string register_summary_line(const RegisterReport& report);

}  // namespace gmf::app
