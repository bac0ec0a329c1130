// SPDX-License-Identifier: MIT
// The protocol and curve tests' pairs: a result whose estimate is off the identity ground truth
// by a known rotation (about `axis`) and translation, so its RE and TE are known.
#pragma once

#include <Eigen/Geometry>
#include <cmath>
#include <string>

#include "gmf/core/transform.hpp"
#include "gmf/evaluation/protocol.hpp"

namespace gmf::test {

inline evaluation::PairResult pair_off_by(const std::string& scene, double angle_deg, double dt,
                                          bool valid, const Eigen::Vector3d& axis) {
    evaluation::PairResult r;
    r.scene = scene;
    r.valid = valid;
    r.T_tgt_src = make_transform(Eigen::AngleAxisd(angle_deg * M_PI / 180, axis).matrix(),
                                 Eigen::Vector3d(dt, 0, 0));
    return r;
}

}  // namespace gmf::test
