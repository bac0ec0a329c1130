// SPDX-License-Identifier: MIT
#include "gmf/evaluation/protocol.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <map>

#include "gmf/core/error.hpp"

namespace gmf::evaluation {

std::string dataset_for_benchmark(const std::string& benchmark) {
    return benchmark == "KITTI" ? "KITTI" : "3DMatch";
}

Protocol Protocol::for_dataset(const std::string& name) {
    std::string n = name;
    std::transform(n.begin(), n.end(), n.begin(), [](unsigned char c) { return std::tolower(c); });
    Protocol p;
    if (n == "3dmatch" || n == "3dlomatch" || n == "synthetic") {
        p.name = name;
        return p;  // the defaults are 3DMatch's
    }
    if (n == "kitti") {
        p.name = "KITTI";
        p.max_rotation_deg = 5.0;
        p.max_translation_m = 0.60;
        p.inlier_threshold_m = 0.60;
        return p;
    }
    throw InvalidArgument("Protocol: unknown dataset '" + name +
                          "' (known: 3DMatch, 3DLoMatch, KITTI, synthetic)");
}

void Protocol::validate() const {
    if (!(max_rotation_deg > 0 && max_rotation_deg <= 180)) {
        throw InvalidArgument("Protocol.max_rotation_deg = " + std::to_string(max_rotation_deg) +
                              ": must be in (0, 180]");
    }
    if (!(max_translation_m > 0)) {
        throw InvalidArgument("Protocol.max_translation_m = " + std::to_string(max_translation_m) +
                              ": must be positive");
    }
    if (!(inlier_threshold_m > 0)) {
        throw InvalidArgument("Protocol.inlier_threshold_m = " +
                              std::to_string(inlier_threshold_m) + ": must be positive");
    }
}

void score_pair(PairResult& r, const Protocol& p) {
    r.rotation_error_deg =
        rotation_error_deg(r.T_tgt_src.topLeftCorner<3, 3>(), r.T_gt.topLeftCorner<3, 3>());
    r.translation_error_m =
        translation_error_m(r.T_tgt_src.topRightCorner<3, 1>(), r.T_gt.topRightCorner<3, 1>());
    r.success = r.valid && r.rotation_error_deg < p.max_rotation_deg &&
                r.translation_error_m < p.max_translation_m;
}

Summary summarize(const std::vector<PairResult>& results) {
    Summary s;
    s.pairs = results.size();
    if (results.empty()) return s;
    std::map<std::string, std::pair<std::size_t, std::size_t>> per_scene;  // successes, pairs
    double auc_sum = 0.0, hard_sum = 0.0, outvoted_sum = 0.0;
    std::size_t auc_pairs = 0, hard_pairs = 0;
    for (const auto& r : results) {
        auto& sc = per_scene[r.scene];
        ++sc.second;
        if (r.success) {
            ++s.successes;
            ++sc.first;
            s.re_deg += r.rotation_error_deg;
            s.te_m += r.translation_error_m;
        }
        s.invalid += !r.valid;
        s.ip += r.inliers.precision;
        s.ir += r.inliers.recall;
        s.f1 += r.inliers.f1;
        s.input_inlier_ratio += r.input_inlier_ratio;
        s.mean_correspondences += double(r.num_correspondences);
        s.mean_time_ms += r.time_ms;
        if (std::isfinite(r.weight_auc)) {
            auc_sum += r.weight_auc;
            ++auc_pairs;
        }
        if (std::isfinite(r.hard_auc)) {
            hard_sum += r.hard_auc;
            ++hard_pairs;
            if (r.outvoted) {
                outvoted_sum += r.hard_auc;
                ++s.outvoted;
            }
        }
    }
    if (auc_pairs) s.weight_auc = auc_sum / double(auc_pairs);
    if (hard_pairs) s.hard_auc = hard_sum / double(hard_pairs);
    if (s.outvoted) s.hard_auc_outvoted = outvoted_sum / double(s.outvoted);
    const double n = double(s.pairs);
    s.rr = double(s.successes) / n;
    if (s.successes) {
        s.re_deg /= double(s.successes);
        s.te_m /= double(s.successes);
    }
    s.ip /= n;
    s.ir /= n;
    s.f1 /= n;
    s.input_inlier_ratio /= n;
    s.mean_correspondences /= n;
    s.mean_time_ms /= n;
    for (const auto& [scene, sc] : per_scene) s.scene_rr += double(sc.first) / double(sc.second);
    s.scene_rr /= double(per_scene.size());
    return s;
}

}  // namespace gmf::evaluation
