// SPDX-License-Identifier: MIT
#include "gmf/pipeline/method_choice.hpp"

namespace gmf::pipeline {

// Decided by docs/sc2pcr.md's table: on both synthetic test splits, the campaign's val set and
// the real redkitchen pairs, SC²-PCR scores above RANSAC-50k (81.0 / 41.9 against 69.0 / 35.5 RR
// on the shipped models' test split; 100 / 62.5 against 100 / 25.0 on the real pairs), and no
// shipped learned model reaches RANSAC yet, with images or without (README demo: PointDSC+GMF
// 72.6 / 11.5 against RANSAC-50k's 85.5 / 34.6). The campaign's models (docs/training.md "The
// campaign") change the row with images when they ship and beat SC²-PCR.
AutoMethod auto_method(bool with_images) {
    const std::string scores =
        " (docs/sc2pcr.md: 81.0 / 41.9 RR on the synthetic 3DMatch / 3DLoMatch-like test split "
        "against RANSAC-50k's 69.0 / 35.5)";
    if (with_images) {
        return {"sc2pcr",
                "auto: sc2pcr; with images too, no shipped learned model beats it yet" + scores};
    }
    return {"sc2pcr", "auto: sc2pcr, the best shipped method without images" + scores};
}

std::string auto_method_help() {
    return "the shipped method that scores best for the inputs given: sc2pcr today, with or "
           "without images";
}

}  // namespace gmf::pipeline
