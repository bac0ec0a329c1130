// SPDX-License-Identifier: MIT
// The evaluation protocol of spec §6: success thresholds per dataset, and the aggregation of pair
// results into RR (pair- and scene-level), RE/TE over successful pairs, and mean IP/IR/F1.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "gmf/evaluation/metrics.hpp"

namespace gmf::evaluation {

struct Protocol {
    std::string name = "3DMatch";
    double max_rotation_deg = 15.0;   // success: RE below this [deg]
    double max_translation_m = 0.30;  // success: TE below this [m]
    double inlier_threshold_m = 0.10; // τ for ground-truth inlier labels [m]

    // 3DMatch and 3DLoMatch: 15°, 30 cm, τ = 10 cm. KITTI: 5°, 60 cm, τ = 60 cm.
    static Protocol for_dataset(const std::string& name);
    void validate() const;
};

// The dataset whose protocol and registration settings a benchmark folder of the 3DMatch layout
// takes: "KITTI" for the KITTI benchmark (as `gmf prepare kitti` names it), "3DMatch" for every
// other one (3DMatch, 3DLoMatch, the synthetic benchmarks).
std::string dataset_for_benchmark(const std::string& benchmark);

// One registered pair. `valid` is false when the method returned no transform (it then counts as a
// failure, never silently as identity).
struct PairResult {
    std::string scene;
    int i = -1;  // target fragment (gt.log: p_i = T p_j)
    int j = -1;  // source fragment
    bool valid = false;
    std::string reason;
    Eigen::Matrix4d T_tgt_src = Eigen::Matrix4d::Identity();
    Eigen::Matrix4d T_gt = Eigen::Matrix4d::Identity();
    double rotation_error_deg = 0.0;
    double translation_error_m = 0.0;
    bool success = false;
    InlierScores inliers;             // predicted mask vs ground-truth labels
    double input_inlier_ratio = 0.0;  // fraction of putative correspondences that are inliers
    std::size_t num_correspondences = 0;
    double time_ms = 0.0;             // estimation time (descriptors excluded)
    // ranking_auc of a learned method's inlier probabilities against the ground-truth labels;
    // NaN for a method that gives none (the classical ones).
    double weight_auc = std::numeric_limits<double>::quiet_NaN();
    // The same probabilities ranking the true inliers against the false matches of the strongest
    // wrong SC²-PCR hypothesis alone (training::hard_auc); NaN where not measured or none exists.
    // `outvoted`: that wrong hypothesis has at least as many inliers as the truth, so the
    // most-inliers pick fails unless the model's scores break the tie.
    double hard_auc = std::numeric_limits<double>::quiet_NaN();
    bool outvoted = false;
    bool repeated = false;            // synthetic pairs whose overlap holds repeated geometry
    double overlap = -1.0;            // from gt_overlap.log / pairs.csv; -1 when unknown
    // The pair could not be processed (a fragment file unreadable, its descriptors failing):
    // `reason` holds the error; it counts as a failure and the evaluation goes on.
    bool error = false;
};

// A PairResult holding the identity and ground truth of a pair record that has them
// (data::FragmentPair, training::PairSample), its results still to fill.
template <typename Pair>
PairResult pair_result_for(const Pair& p) {
    PairResult r;
    r.scene = p.scene;
    r.i = p.i;
    r.j = p.j;
    r.T_gt = p.T_gt;
    r.repeated = p.repeated;
    r.overlap = p.overlap;
    return r;
}

// Fills the error fields and `success` of `r` from r.T_tgt_src and r.T_gt.
void score_pair(PairResult& r, const Protocol& p);

struct Summary {
    std::size_t pairs = 0;
    std::size_t successes = 0;
    double rr = 0.0;        // pair-level registration recall, in [0, 1]
    double scene_rr = 0.0;  // mean over scenes of each scene's recall
    double re_deg = 0.0;    // mean RE over successful pairs [deg]
    double te_m = 0.0;      // mean TE over successful pairs [m]
    double ip = 0.0, ir = 0.0, f1 = 0.0;  // means over all pairs, in [0, 1]
    double input_inlier_ratio = 0.0;      // mean over pairs
    double mean_correspondences = 0.0;
    double mean_time_ms = 0.0;
    std::size_t invalid = 0;  // pairs where the method returned no transform
    // Mean weight_auc over the pairs that have one; NaN when none has.
    double weight_auc = std::numeric_limits<double>::quiet_NaN();
    // Mean hard_auc over the pairs that have one, and over the outvoted ones of those.
    double hard_auc = std::numeric_limits<double>::quiet_NaN();
    double hard_auc_outvoted = std::numeric_limits<double>::quiet_NaN();
    std::size_t outvoted = 0;  // pairs with a hard_auc that are outvoted
};

Summary summarize(const std::vector<PairResult>& results);

}  // namespace gmf::evaluation
